# The target lies behind a virtual wall: the arm slides along the wall and stops at the closest
# point it may reach; the statement ends "blocked" (exit code 1), walls never crossed.
MoveTo pose(0.45, -0.35, 0.30) with \y-wall>=-0.15 \timeout=8s;
