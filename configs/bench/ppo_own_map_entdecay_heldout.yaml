# The three seeds of configs/ppo_own_map_entdecay.yaml (the own-map recipe with its entropy
# bonus decaying linearly to 0 over the run), deterministic, no stall recovery, each on its
# own map, on the layouts, budgets and seeds of ppo_heldout.yaml, pooled as one group.
#   occgrid-train configs/ppo_own_map_entdecay.yaml --seeds 0 1 2 --jobs 3 \
#       --out runs/ppo_own_map_entdecay --no-progress-bar
#   occgrid-bench run --spec configs/bench/ppo_own_map_entdecay_heldout.yaml \
#       --out out/ppo_own_map_entdecay --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_own_map_entdecay/seed_0/final_model.zip, label: own-map-entdecay0,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_own_map_entdecay/seed_1/final_model.zip, label: own-map-entdecay1,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_own_map_entdecay/seed_2/final_model.zip, label: own-map-entdecay2,
     options: {stall_recovery: false}}
groups:
  own-map-entdecay: [own-map-entdecay0, own-map-entdecay1, own-map-entdecay2]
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
