# The learned choice of frontier shown the 'gain' features too (configs/ppo_goal_gain.yaml: the
# unsensed fraction round each candidate and its distance to the nearest other group), trained
# and acting with keep_goals: unless_cheaper, its three training seeds, deterministic; beside
# value iteration (the paper's explorer) and the frontier explorer (the same planner choosing
# the cheapest group every time): ppo_heldout.yaml's layouts, budgets and seeds (docs/ppo.md,
# "A learned choice of frontier"). Seed 1, the pick of the procedural validation layouts, was
# agents/policies/ppo_goal.zip from 3b3ee38 to 9bb7dab.
#   occgrid-train configs/ppo_goal_gain.yaml --seeds 0 1 2 --jobs 3 --out runs/ppo_goal_gain \
#       --no-progress-bar
#   occgrid-bench run --spec configs/bench/ppo_goal_gain_heldout.yaml --out out/ppo_goal_gain --jobs 2
#   # the same with --seed-start 8100000 and 8200000: layouts and run seeds of the fresh checks
explorers:
  - {name: ppo_goal, path: runs/ppo_goal_gain/seed_0/final_model.zip, options: {keep_goals: unless_cheaper}, label: gain-0}
  - {name: ppo_goal, path: runs/ppo_goal_gain/seed_1/final_model.zip, options: {keep_goals: unless_cheaper}, label: gain-1}
  - {name: ppo_goal, path: runs/ppo_goal_gain/seed_2/final_model.zip, options: {keep_goals: unless_cheaper}, label: gain-2}
  - value_iteration
  - frontier
groups:
  gain: [gain-0, gain-1, gain-2]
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
