# configs/ppo_own_map_finetune.yaml run a second time on its own models (150k decisions
# more without the entropy bonus), deterministic, no stall recovery, each on its own map, on
# the layouts, budgets and seeds of ppo_heldout.yaml, pooled as one group.
#   occgrid-train configs/ppo_own_map_finetune.yaml --seeds 0 1 2 --jobs 3 \
#       --set "init_from=runs/ppo_own_map_finetune/seed_{seed}/final_model.zip" \
#       --out runs/ppo_own_map_finetune2 --no-progress-bar
#   occgrid-bench run --spec configs/bench/ppo_own_map_finetune2_heldout.yaml \
#       --out out/ppo_own_map_finetune2 --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_own_map_finetune2/seed_0/final_model.zip, label: own-map-finetuned-twice0,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_own_map_finetune2/seed_1/final_model.zip, label: own-map-finetuned-twice1,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_own_map_finetune2/seed_2/final_model.zip, label: own-map-finetuned-twice2,
     options: {stall_recovery: false}}
groups:
  own-map-finetuned-twice: [own-map-finetuned-twice0, own-map-finetuned-twice1, own-map-finetuned-twice2]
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
