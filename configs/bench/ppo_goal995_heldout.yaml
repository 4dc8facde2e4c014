# configs/ppo_goal.yaml with a longer horizon and a cost of time (ppo.gamma 0.995 per choice,
# about 200 s ahead; env_kwargs.reward.time -5e-5 per control step), three training seeds,
# deterministic: ppo_heldout.yaml's layouts, budgets and seeds (docs/ppo.md, "A learned choice
# of frontier"; value iteration's and the frontier explorer's rows: ppo_goal_heldout.yaml).
#   occgrid-train configs/ppo_goal.yaml --seeds 0 1 2 --jobs 3 --set ppo.gamma=0.995 \
#       --set env_kwargs.reward.time=-5e-5 --out runs/ppo_goal995 --no-progress-bar
#   occgrid-bench run --spec configs/bench/ppo_goal995_heldout.yaml --out out/ppo_goal995 --jobs 2
#   # the same with --seed-start 8100000: layouts and run seeds never evaluated before
explorers:
  - {name: ppo_goal, path: runs/ppo_goal995/seed_0/final_model.zip, options: {keep_goals: never}, label: goal-0}
  - {name: ppo_goal, path: runs/ppo_goal995/seed_1/final_model.zip, options: {keep_goals: never}, label: goal-1}
  - {name: ppo_goal, path: runs/ppo_goal995/seed_2/final_model.zip, options: {keep_goals: never}, label: goal-2}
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
