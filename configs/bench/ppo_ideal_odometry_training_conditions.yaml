# The three training seeds of configs/ppo_ideal_odometry.yaml in the conditions they were
# trained in: exact wheel odometry (the same env section as the training config) and the env's
# grid (mapper_kind: null), deterministic, no stall recovery; the layouts, budgets and seeds of
# ppo_heldout.yaml. Separates what the policies learnt from the move to the default odometry
# and the own map (ppo_ideal_odometry_heldout.yaml).
#   occgrid-bench run --spec configs/bench/ppo_ideal_odometry_training_conditions.yaml \
#       --out out/ppo_ideal_odometry_training_conditions --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_ideal_odometry/seed_0/final_model.zip, label: ideal-seed0,
     options: {stall_recovery: false, mapper_kind: null}}
  - {name: ppo, path: runs/ppo_ideal_odometry/seed_1/final_model.zip, label: ideal-seed1,
     options: {stall_recovery: false, mapper_kind: null}}
  - {name: ppo, path: runs/ppo_ideal_odometry/seed_2/final_model.zip, label: ideal-seed2,
     options: {stall_recovery: false, mapper_kind: null}}
groups:
  ideal: [ideal-seed0, ideal-seed1, ideal-seed2]
env:
  odometry: {encoder_resolution: 0.0, wheel_scale: 1.0, wheel_diameter_ratio: 1.0,
             wheelbase_ratio: 1.0, slip_std: 0.0, travel_noise_std: 0.0}
worlds:
  - maze
  - office
  - "gen:mixed"
  - "gen:mixed:size=1.5"
  - "gen:maze:size=1.5"
  - occgrid_env/maps/example.yaml
  - assets/paper/heldout/ring.yaml
world_times:
  maze: 1320
  office: 1200
  "gen:mixed": 300
  "gen:mixed:size=1.5": 600
  "gen:maze:size=1.5": 600
  occgrid_env/maps/example.yaml: 600
  assets/paper/heldout/ring.yaml: 600
seeds: 5
seed_start: 7000000
