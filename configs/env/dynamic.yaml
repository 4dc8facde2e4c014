# Section 6 of the paper: a decay factor gamma < 1 so that recent readings outweigh old ones
# (for worlds that change). gamma is applied once per env step (0.1 s).
grid:
  gamma: 0.999
