# Declare once what must hold for every move that follows.
always \z-wall>=0.12 \x-wall(links=tcp)<=0.6 \speed<=0.3;
let a = pose(0.40, 0.10, 0.30);
MoveTo a;
MoveTo a + (0, -0.2, -0.1);   # the z-wall keeps the TCP (and elbow) above 12 cm
Stop;
