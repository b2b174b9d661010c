# The target lies behind a virtual wall: the arm slides along the wall and stops at the closest
# point it may reach; the statement ends "blocked" (exit code 1), walls never crossed.  (A constant
# target behind its own wall is refused before motion; `here + (...)` is known only at run time.)
MoveTo pose(0.45, -0.05, 0.30);
MoveTo here + (0, -0.30, 0) with \y-wall>=-0.15 \timeout=8s;
