# The three seeds of configs/ppo_own_map.yaml with the checkpoint each keeps after
# agents.training.selection (deterministic runs on configs/bench/ppo_selection.yaml's
# validation layouts), on the layouts, budgets and seeds of ppo_heldout.yaml, pooled as one
# group, beside their final models (ppo_own_map_heldout.yaml's rows).
#   python -m agents.training.selection runs/ppo_own_map/seed_0 runs/ppo_own_map/seed_1 \
#       runs/ppo_own_map/seed_2 --from 300000 --every 50000 --jobs 2 --out out/selection
#   occgrid-bench run --spec configs/bench/ppo_own_map_selected_heldout.yaml \
#       --out out/ppo_own_map_selected --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_own_map/seed_0/selected_model.zip, label: own-map-selected0,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_own_map/seed_1/selected_model.zip, label: own-map-selected1,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_own_map/seed_2/selected_model.zip, label: own-map-selected2,
     options: {stall_recovery: false}}
groups:
  own-map-selected: [own-map-selected0, own-map-selected1, own-map-selected2]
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
