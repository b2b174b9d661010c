MoveTo object with \y-wall>=3s;
