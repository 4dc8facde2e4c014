# The three seeds of configs/ppo_own_map.yaml fine-tuned by configs/ppo_own_map_finetune.yaml
# (no entropy bonus, 150k decisions more), deterministic, no stall recovery, each on its own
# map, on the layouts, budgets and seeds of ppo_heldout.yaml, pooled as one group.
#   occgrid-train configs/ppo_own_map_finetune.yaml --seeds 0 1 2 --jobs 3 \
#       --out runs/ppo_own_map_finetune --no-progress-bar
#   occgrid-bench run --spec configs/bench/ppo_own_map_finetune_heldout.yaml \
#       --out out/ppo_own_map_finetune --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_own_map_finetune/seed_0/final_model.zip, label: own-map-finetuned0,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_own_map_finetune/seed_1/final_model.zip, label: own-map-finetuned1,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_own_map_finetune/seed_2/final_model.zip, label: own-map-finetuned2,
     options: {stall_recovery: false}}
groups:
  own-map-finetuned: [own-map-finetuned0, own-map-finetuned1, own-map-finetuned2]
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
