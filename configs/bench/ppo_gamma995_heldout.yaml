# The shipped policy sharpened on its own map with a longer horizon: the fine-tune of
# configs/ppo_own_map_finetune.yaml (no entropy bonus, 150k decisions on its own map's images)
# from the shipped policy with gamma 0.995 instead of 0.99 (at 0.4 s a decision, about 6.4 m
# of travel ahead instead of 3.2 m: a way round through a maze is longer than the view's
# half-width), six fine-tuning seeds, deterministic, no stall recovery, each on its own map,
# beside the shipped policy on its own map and value iteration: ppo_heldout.yaml's layouts,
# budgets and seeds.
#   occgrid-train configs/ppo_own_map_finetune.yaml --seeds 3 4 5 6 7 8 --jobs 3 \
#       --set init_from=agents/policies/ppo_random.zip --set ppo.gamma=0.995 \
#       --out runs/ppo_gamma995 --no-progress-bar
#   occgrid-bench run --spec configs/bench/ppo_gamma995_heldout.yaml --out out/ppo_gamma995 --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_gamma995/seed_3/final_model.zip, label: gamma995-3,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_gamma995/seed_4/final_model.zip, label: gamma995-4,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_gamma995/seed_5/final_model.zip, label: gamma995-5,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_gamma995/seed_6/final_model.zip, label: gamma995-6,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_gamma995/seed_7/final_model.zip, label: gamma995-7,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_gamma995/seed_8/final_model.zip, label: gamma995-8,
     options: {stall_recovery: false}}
  - {name: ppo, label: shipped-own-map,
     options: {stall_recovery: false, mapper_kind: correlative}}
  - value_iteration
groups:
  gamma995: [gamma995-3, gamma995-4, gamma995-5, gamma995-6, gamma995-7, gamma995-8]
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
