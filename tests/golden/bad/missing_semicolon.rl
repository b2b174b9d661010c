MoveTo object
Wait 2s;
