# Section 6 of the paper: a decay factor gamma < 1 so that recent readings outweigh old ones
# (for worlds that change: gym.make("OccGrid-Dynamic-v0", config="configs/env/dynamic.yaml")).
# gamma is applied once per env step (0.1 s); the paper gives no value.
grid:
  gamma: 0.999
