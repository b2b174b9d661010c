MoveTo object with \compliant-behaviour(K=3);
