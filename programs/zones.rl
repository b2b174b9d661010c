# Fly-by zones (RAPID's zonedata): a move with \zone=r hands over to the next move once its TCP
# is within r of its target, so the corner is rounded and passed without stopping; the hand-over
# looks across procedure calls and loop iterations.  A move before a Wait, a condition or the
# program's end stops there (RAPID's fine).
def corner(p) {
  MoveTo p with \zone=2cm;
}
MoveTo pose(0.40, 0.0, 0.40);
MoveTo pose(0.46, 0.0, 0.40) with \speed<=0.2 \zone=2cm;
repeat 2 {
  corner(pose(0.46, 0.06, 0.40));
  MoveTo pose(0.41, 0.03, 0.40) with \zone=2cm;
  MoveTo pose(0.46, 0.0, 0.40) with \zone=2cm;
}
MoveTo pose(0.50, -0.04, 0.40);
Wait 0.1s;
MoveC pose(0.47, -0.07, 0.40), pose(0.44, -0.04, 0.40) with \zone=1cm;
MoveTo pose(0.44, -0.04, 0.34);
