# Validation maps for choosing among trained models (assets/rosmaps/README.md, "validation/"):
# two SLAM maps made by others (a small warehouse, a flat with a kitchen), 3 run seeds each
# from 9100000, which no held-out spec uses, 30 and 10 simulated minutes. Beside
# ppo_selection.yaml's procedural layouts (the pick of docs/ppo.md: lowest mean time to 95 %
# over both sets' runs). Pass the models with --explorers, e.g.
#   occgrid-bench run --spec configs/bench/rosmaps_validation.yaml --out out/val_real --jobs 2 \
#       --explorers "ppo_goal:runs/ppo_goal_cheaper/seed_3/final_model.zip,frontier,value_iteration"
explorers:
  - frontier
  - value_iteration
worlds:
  - assets/rosmaps/validation/small_warehouse.yaml
  - assets/rosmaps/validation/kitchen.yaml
world_times:
  assets/rosmaps/validation/small_warehouse.yaml: 1800
  assets/rosmaps/validation/kitchen.yaml: 600
seeds: 3
seed_start: 9100000
