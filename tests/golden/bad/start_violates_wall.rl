MoveTo object with \y-wall>=0.1;
