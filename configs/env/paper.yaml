# The paper's experiment as closely as this env models it: 24 sonars of 15 cm, a Khepera
# at a typical controller speed, noisy odometry, the plain Bayes update with no decay.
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
coverage_target: 0.99
