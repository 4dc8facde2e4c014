# The shipped recipe (configs/ppo_random.yaml) sharpened on its own map: the shipped policy
# and the recipe's three training seeds, each fine-tuned by configs/ppo_own_map_finetune.yaml
# (no entropy bonus, 150k decisions, trained on its own correlative map's images), then
# deterministic, no stall recovery, each on its own map (the mapper their models save), beside
# value iteration: the layouts, budgets and seeds of ppo_heldout.yaml.
#   occgrid-train configs/ppo_random.yaml --seeds 0 1 2 --jobs 2 --out runs/ppo_seeds
#   occgrid-train configs/ppo_own_map_finetune.yaml --seeds 0 1 2 --jobs 3 \
#       --set "init_from=runs/ppo_seeds/seed_{seed}/final_model.zip" \
#       --out runs/ppo_recipe_sharpened --no-progress-bar
#   occgrid-train configs/ppo_own_map_finetune.yaml --seed 3 \
#       --set init_from=agents/policies/ppo_random.zip \
#       --out runs/ppo_shipped_sharpened --no-progress-bar
#   occgrid-bench run --spec configs/bench/ppo_sharpened_heldout.yaml --out out/ppo_sharpened --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_recipe_sharpened/seed_0/final_model.zip, label: sharpened0,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_recipe_sharpened/seed_1/final_model.zip, label: sharpened1,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_recipe_sharpened/seed_2/final_model.zip, label: sharpened2,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_shipped_sharpened/final_model.zip, label: shipped-sharpened,
     options: {stall_recovery: false}}
  - value_iteration
groups:
  sharpened: [sharpened0, sharpened1, sharpened2]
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
