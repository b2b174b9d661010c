MoveTo object with \visibilty;
MoveTo pose(1, 2);
Wait 3m;
