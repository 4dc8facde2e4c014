# Learned explorers on their own (deterministic, no stall recovery) against value iteration,
# on layouts none of them was trained or tuned on: the built-in maze and office at the paper's
# times (22 and 20 simulated minutes), procedural layouts of held-out seeds (a new layout per
# seed: 1 m mixed for 5 min; 1.5 m mixed and 1.5 m maze for 10 min) and the two ROS map files
# (10 min). Pass the policy to compare with --explorers, e.g.
#   occgrid-bench run --spec configs/bench/ppo_heldout.yaml --out out/ppo_heldout --jobs 2 \
#       --explorers "ppo@stall_recovery=false,ppo:runs/x/final_model.zip@stall_recovery=false,value_iteration"
explorers:
  - ppo@stall_recovery=false     # the shipped policy, argmax actions only
  - value_iteration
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
