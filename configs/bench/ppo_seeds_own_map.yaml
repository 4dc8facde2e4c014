# The three training seeds of configs/ppo_random.yaml (the shipped recipe, trained on the env's
# grid at raw dead reckoning), each acting deterministically with no stall recovery on its own
# correlative map, pooled as one group: the layouts, budgets and seeds of ppo_heldout.yaml.
# Compare with ppo_seeds_heldout.yaml (the same policies on the env's grid).
#   occgrid-train configs/ppo_random.yaml --seeds 0 1 2 --jobs 3 --out runs/ppo_seeds
#   occgrid-bench run --spec configs/bench/ppo_seeds_own_map.yaml --out out/ppo_seeds_own_map --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_seeds/seed_0/final_model.zip, label: recipe-seed0,
     options: {stall_recovery: false, mapper_kind: correlative}}
  - {name: ppo, path: runs/ppo_seeds/seed_1/final_model.zip, label: recipe-seed1,
     options: {stall_recovery: false, mapper_kind: correlative}}
  - {name: ppo, path: runs/ppo_seeds/seed_2/final_model.zip, label: recipe-seed2,
     options: {stall_recovery: false, mapper_kind: correlative}}
groups:
  recipe: [recipe-seed0, recipe-seed1, recipe-seed2]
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
