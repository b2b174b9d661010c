# Hold the pose but yield to a human push (run with programs/scenarios/push_side.toml);
# scenario: scenarios/push_side.toml
# the wall still holds while the arm gives way.
Wait 3s with \compliant-behaviour \y-wall>=-0.08;
