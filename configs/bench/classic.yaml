# The classic explorers on the paper's worlds for the paper's times (section 6: 8, 22 and 20
# simulated minutes), default noisy odometry:
#   occgrid-bench run --spec configs/bench/classic.yaml --out out/classic --jobs 2
explorers:
  - value_iteration
  - value_iteration@preset=paper
  - frontier
  - random
  - wall_follower
worlds: [open, maze, office]
world_times: {open: 480, maze: 1320, office: 1200}
seeds: 5
