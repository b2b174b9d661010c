# Tools (RAPID tooldata): a probe 5 cm out along the TCP's z axis and 2 cm along its x.  With
# \tool=probe the probe's point goes to the target; always \tool=probe makes it the controlled point
# of every statement that follows: targets, walls on the TCP, here and tool offsets (RelTool).
tool probe = pose(0.02, 0, 0.05);

MoveTo pose(0.45, 0.00, 0.25, 180deg, 0, 30deg) with \tool=probe;  # the TCP stays 5 cm above it
always \tool=probe;
MoveTo pose(0.45, 0.10, 0.22) with \z-wall(links=tcp)<=0.26;  # a wall on the TCP holds the probe (the TCP is above it)
MoveTo here + tool(0, 0, -5cm);  # 5 cm back along the probe's own z axis
