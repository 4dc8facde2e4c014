# The paper's experiment as closely as this env models it: 24 sonars of 15 cm, a Khepera
# at a typical controller speed, noisy odometry, the plain Bayes update of eq. (1): no decay
# and no log-odds clamp (the paper has neither; with the default clamp of +-4 every path step
# would cost the paper's explorer at least p(occ) = 0.018 and its capped V would be flat).
# Run a world with: gymnasium.make("OccGrid-Maze-v0", config="configs/env/paper.yaml")
sonar:
  n_beams: 24
  max_range: 0.15
odometry:
  wheel_scale: 0.915
  wheel_diameter_ratio: 1.0003
  wheelbase_ratio: 0.92
  slip_std: 0.003
  travel_noise_std: 0.001
grid:
  gamma: 1.0
  clamp_min: null
  clamp_max: null
coverage_target: 0.99
