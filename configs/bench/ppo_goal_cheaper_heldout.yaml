# The learned choice of frontier trained with keep_goals: unless_cheaper
# (configs/ppo_goal_cheaper.yaml: a kept group replaced only by one no dearer by explore_lite's
# rule), its four training seeds, deterministic, acting as trained; beside value iteration (the
# paper's explorer), the frontier explorer (the same planner choosing the cheapest group every
# time) and configs/ppo_goal.yaml's seed 0 (choosing afresh at every replan, as trained):
# ppo_heldout.yaml's layouts, budgets and seeds (docs/ppo.md, "A learned choice of frontier").
# Seed 3, the pick of the validation layouts with real maps among them, is agents/policies/ppo_goal.zip.
#   occgrid-train configs/ppo_goal_cheaper.yaml --seeds 0 1 2 3 --jobs 4 --out runs/ppo_goal_cheaper \
#       --no-progress-bar
#   occgrid-bench run --spec configs/bench/ppo_goal_cheaper_heldout.yaml --out out/ppo_goal_cheaper --jobs 2
#   # the same with --seed-start 8100000 and 8200000: layouts and run seeds of the fresh checks
explorers:
  - {name: ppo_goal, path: runs/ppo_goal_cheaper/seed_0/final_model.zip, options: {keep_goals: unless_cheaper}, label: cheaper-0}
  - {name: ppo_goal, path: runs/ppo_goal_cheaper/seed_1/final_model.zip, options: {keep_goals: unless_cheaper}, label: cheaper-1}
  - {name: ppo_goal, path: runs/ppo_goal_cheaper/seed_2/final_model.zip, options: {keep_goals: unless_cheaper}, label: cheaper-2}
  - {name: ppo_goal, path: runs/ppo_goal_cheaper/seed_3/final_model.zip, options: {keep_goals: unless_cheaper}, label: cheaper-3}
  - {name: ppo_goal, path: runs/ppo_goal/seed_0/final_model.zip, options: {keep_goals: never}, label: goal-0}
  - value_iteration
  - frontier
groups:
  cheaper: [cheaper-0, cheaper-1, cheaper-2, cheaper-3]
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
