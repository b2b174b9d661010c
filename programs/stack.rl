# Stack a box on a box and leave the ball alone: pick the green box, lift it, carry it over the
# blue box, lower it onto the blue box's top and let it go.
# scenario: scenarios/stack.toml
Grasp green_box with \speed<=0.4;
MoveTo here + (0, 0, 0.15) with \speed<=0.3;
MoveTo above blue_box by 8cm with \speed<=0.3;
MoveTo here + (0, 0, -0.048) with \speed<=0.15;
Release;
