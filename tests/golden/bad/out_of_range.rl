MoveTo object with \speed<=5;
