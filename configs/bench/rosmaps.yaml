# Explorers on ROS maps that other people made with a real SLAM run (assets/rosmaps/README.md:
# TurtleBot3 World, AWS RoboMaker's small house and bookstore, shrunk to the Khepera's scale),
# never used for design, tuning, training or model selection here: the arena for 10 simulated
# minutes, the house and the bookstore (about 4 m^2 free each, almost twice the office's whole
# 1.5 m x 1.5 m) for 30. Deterministic explorers, no stall recovery.
#   occgrid-bench run --spec configs/bench/rosmaps.yaml --out out/rosmaps --jobs 2
explorers:
  - value_iteration
  - frontier
  - ppo_goal
worlds:
  - assets/rosmaps/turtlebot3_world.yaml
  - assets/rosmaps/small_house.yaml
  - assets/rosmaps/bookstore.yaml
world_times:
  assets/rosmaps/turtlebot3_world.yaml: 600
  assets/rosmaps/small_house.yaml: 1800
  assets/rosmaps/bookstore.yaml: 1800
seeds: 5
seed_start: 7000000
