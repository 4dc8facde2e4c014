# The frontier-channel recipe's training seeds on their own (deterministic, no stall
# recovery) against value iteration and the shipped policy, on the held-out layouts and
# budgets of ppo_heldout.yaml. Train them first:
#   occgrid-train configs/ppo_frontier.yaml --seeds 0 1 2 --jobs 3 --out runs/ppo_frontier
#   occgrid-bench run --spec configs/bench/ppo_frontier_heldout.yaml --out out/ppo_frontier --jobs 2
# summary.md's aggregate table has a row per seed's final model and one over the three
# pooled (group "frontier"), with stratified bootstrap intervals. --seed-start 8100000 runs
# the same on layouts and run seeds no explorer here was ever evaluated on.
explorers:
  - {name: ppo, path: runs/ppo_frontier/seed_0/final_model.zip, label: frontier-seed0,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_frontier/seed_1/final_model.zip, label: frontier-seed1,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_frontier/seed_2/final_model.zip, label: frontier-seed2,
     options: {stall_recovery: false}}
  - ppo@stall_recovery=false     # the shipped policy, argmax actions only
  - value_iteration
groups:
  frontier: [frontier-seed0, frontier-seed1, frontier-seed2]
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
