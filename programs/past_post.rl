# A move past a post in its straight path (issue 25): the hand's fingers would graze the post
# (programs/scenarios/post.toml); every link keeps the default 2 cm clearance from it, so the
# hand slides along the post's round side and reaches the target.
# scenario: scenarios/post.toml
MoveTo pose(0.45, -0.25, 0.22);
MoveTo pose(0.45, 0.25, 0.22);
