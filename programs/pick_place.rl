# Pick the ball, lift it 10 cm, carry it 15 cm sideways, put it on the table and let it go.
# scenario: scenarios/pick_place.toml
Grasp ball with \speed<=0.3;
MoveTo here + (0, 0, 0.10) with \speed<=0.2;
MoveTo here + (0, -0.15, 0) with \speed<=0.2;
MoveTo here + (0, 0, -0.10) with \speed<=0.1;
Release;
