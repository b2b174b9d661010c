# Objects by name: go to the blue box, which the camera finds by its colour and shape, back up,
# then look at the red ball from above while keeping it in view (the ball is left where it lies).
# scenario: scenarios/two_objects.toml
MoveTo blue_box with \speed<=0.3;
MoveTo pose(0.45, 0.05, 0.40);
MoveTo above red_ball by 10cm with \visibility(of=red_ball);
