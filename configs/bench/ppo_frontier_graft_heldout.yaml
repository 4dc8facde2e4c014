# The shipped policy with a map of where to go grafted on (configs/ppo_frontier_graft.yaml:
# ego_map_frontier's third channel started at zero weights, then 150k decisions on its own
# map's images without the entropy bonus), three fine-tuning seeds, deterministic, no stall
# recovery, each on its own map (the mapper their models save), beside the shipped policy on
# its own map and value iteration: the layouts, budgets and seeds of ppo_heldout.yaml.
#   occgrid-train configs/ppo_frontier_graft.yaml --seeds 3 4 5 --jobs 3 --no-progress-bar
#   occgrid-bench run --spec configs/bench/ppo_frontier_graft_heldout.yaml --out out/ppo_frontier_graft --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_frontier_graft/seed_3/final_model.zip, label: graft3,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_frontier_graft/seed_4/final_model.zip, label: graft4,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_frontier_graft/seed_5/final_model.zip, label: graft5,
     options: {stall_recovery: false}}
  - {name: ppo, label: shipped-own-map,
     options: {stall_recovery: false, mapper_kind: correlative}}
  - value_iteration
groups:
  graft: [graft3, graft4, graft5]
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
