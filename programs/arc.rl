# MoveC: circular arcs through a via point to a target (RAPID's MoveC).  The first stands in
# the plane x = 0.45 m; the second turns the tool by 30 degrees about its axis on the way.
MoveTo pose(0.45, 0.0, 0.30);
MoveC pose(0.45, 0.10, 0.40), pose(0.45, 0.0, 0.50);
MoveC pose(0.52, -0.05, 0.45), pose(0.40, -0.10, 0.40, 180deg, 0, 30deg) with \speed<=0.2;
