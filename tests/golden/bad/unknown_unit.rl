MoveTo object with \y-wall>=3kg;
