MoveJ [0, 0, 0];
