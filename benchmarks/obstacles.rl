# The obstacle bench's program (issue 25): two walls, the camera's rows and every link kept clear
# of the ten obstacles of benchmarks/obstacles.toml and of the table.
always \y-wall>=-0.35 \z-wall>=0.12;
MoveTo object + (0, 0, 25cm) with \visibility;
MoveTo object + (0, 0, 12cm) with \visibility;
MoveTo pose(0.40, -0.10, 0.40);
