# The three training seeds of configs/ppo_own_map.yaml (trained on their own map's images),
# deterministic, no stall recovery, each acting on its own correlative map (the mapper their
# models save: no mapper_kind needed), pooled as one group, beside the shipped policy on its
# own map and value iteration: the layouts, budgets and seeds of ppo_heldout.yaml.
#   occgrid-train configs/ppo_own_map.yaml --seeds 0 1 2 --jobs 3 --out runs/ppo_own_map
#   occgrid-bench run --spec configs/bench/ppo_own_map_heldout.yaml --out out/ppo_own_map --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_own_map/seed_0/final_model.zip, label: own-map-seed0,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_own_map/seed_1/final_model.zip, label: own-map-seed1,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_own_map/seed_2/final_model.zip, label: own-map-seed2,
     options: {stall_recovery: false}}
  - ppo@stall_recovery=false@mapper_kind=correlative
  - value_iteration
groups:
  own-map: [own-map-seed0, own-map-seed1, own-map-seed2]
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
