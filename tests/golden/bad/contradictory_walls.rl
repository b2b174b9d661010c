MoveTo object with
  \y-wall>=0.2
  \y-wall<=0.1;
