# Work-object frames (RAPID wobjdata): targets given in a fixture's frame, in a frame defined in it,
# a wall in the fixture's frame, and a target in the ball's measured frame.
frame fixture = pose(0.30, -0.05, 0.30, 0, 0, 90deg);  # turned a quarter turn about the world z
frame slot = pose(0.05, -0.05, 0, 0, 0, -90deg) in fixture;  # a frame defined in another frame
always \orientation-speed<=2.5rad/s;

MoveTo pose(0.05, 0.00, 0.12) in fixture;  # world (0.30, 0.00, 0.42), the tool turned 90deg
MoveTo pose(0, 0, 0.10) in slot with \z-wall>=0.05 in fixture;  # world (0.35, 0, 0.40); the wall: world z >= 0.35
MoveTo pose(0, 0, 0.25) in ball;  # 25 cm above the ball, as the camera measures it
