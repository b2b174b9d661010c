MoveTo object with \visibilty;
