# The learned choice of frontier (agents/goal_policy.py, explorer ppo_goal; configs/ppo_goal.yaml),
# its three training seeds, deterministic, a choice at every replan as trained, beside value
# iteration (the paper's explorer) and the frontier explorer (the same planner choosing the
# cheapest group every time): ppo_heldout.yaml's layouts, budgets and seeds (docs/ppo.md, "A
# learned choice of frontier"). Seed 0, the validation pick, was agents/policies/ppo_goal.zip
# until c227a06.
#   occgrid-train configs/ppo_goal.yaml --seeds 0 1 2 --jobs 3 --out runs/ppo_goal --no-progress-bar
#   occgrid-bench run --spec configs/bench/ppo_goal_heldout.yaml --out out/ppo_goal --jobs 2
#   # the same with --seed-start 8100000: layouts and run seeds never evaluated before
explorers:
  - {name: ppo_goal, path: runs/ppo_goal/seed_0/final_model.zip, options: {keep_goals: never}, label: goal-0}
  - {name: ppo_goal, path: runs/ppo_goal/seed_1/final_model.zip, options: {keep_goals: never}, label: goal-1}
  - {name: ppo_goal, path: runs/ppo_goal/seed_2/final_model.zip, options: {keep_goals: never}, label: goal-2}
  - value_iteration
  - frontier
groups:
  goal: [goal-0, goal-1, goal-2]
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
