# MoveC: circular arcs through a via point to a target (RAPID's MoveC).  The first stands in
# the plane x = 0.45 m; the second turns the tool by 30 degrees about its axis on the way.
MoveTo pose(0.45, 0.0, 0.32);
MoveC pose(0.45, 0.08, 0.40), pose(0.45, 0.0, 0.48);
MoveC pose(0.51, -0.04, 0.44), pose(0.42, -0.08, 0.40, 180deg, 0, 30deg) with \speed<=0.25;
