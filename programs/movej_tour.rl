# Joint-space moves (Ruckig in joint space), then back home.
MoveJ [0.4, -0.5, 0.2, -2.0, 0.1, 1.6, 0.9] with \timeout=10s;
MoveJ [0, -45deg, 0, -135deg, 0, 90deg, 45deg];
