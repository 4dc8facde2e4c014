# The three training seeds of configs/ppo_ideal_odometry.yaml, each acting deterministically
# with no stall recovery on its own map (mapper_kind: correlative: the correlative mapper value
# iteration plans on, built from the sonar and the default noisy odometry), pooled as one group,
# beside the shipped policy on its own map and value iteration: the layouts, budgets and seeds
# of ppo_heldout.yaml.
#   occgrid-train configs/ppo_ideal_odometry.yaml --seeds 0 1 2 --jobs 3 --out runs/ppo_ideal_odometry
#   occgrid-bench run --spec configs/bench/ppo_ideal_odometry_heldout.yaml --out out/ppo_ideal_odometry --jobs 2
#   ... --seed-start 8100000: layouts and run seeds never evaluated before
explorers:
  - {name: ppo, path: runs/ppo_ideal_odometry/seed_0/final_model.zip, label: ideal-seed0,
     options: {stall_recovery: false, mapper_kind: correlative}}
  - {name: ppo, path: runs/ppo_ideal_odometry/seed_1/final_model.zip, label: ideal-seed1,
     options: {stall_recovery: false, mapper_kind: correlative}}
  - {name: ppo, path: runs/ppo_ideal_odometry/seed_2/final_model.zip, label: ideal-seed2,
     options: {stall_recovery: false, mapper_kind: correlative}}
  - ppo@stall_recovery=false@mapper_kind=correlative
  - value_iteration
groups:
  ideal: [ideal-seed0, ideal-seed1, ideal-seed2]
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
