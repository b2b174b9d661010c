# A pose with orientation: XYZ Euler angles, here tool down and turned 30 degrees about z.
MoveTo pose(0.40, 0.10, 0.35, 180deg, 0, 30deg) with \speed<=0.25;
Wait 500ms;
