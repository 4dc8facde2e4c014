# The PPO explorer against the random walk and value iteration on worlds it never saw
# (occgrid-bench run --spec configs/bench/ppo_eval.yaml --out out/ppo_eval --jobs 2).
# The built-in maze and office for the paper's times there (22 and 20 simulated minutes),
# and procedural layouts: 1 m for 5 min, 1.5 m (the shipped policy's training size) for
# 10 min, a new layout per seed. Seeds start far from those training used.
explorers:
  - ppo                          # the shipped policy, deterministic, with stall recovery
  - ppo@stall_recovery=false     # pure argmax actions
  - ppo@deterministic=false      # sampled actions
  - random
  - value_iteration
worlds: [maze, office, "gen:mixed", "gen:mixed:size=1.5"]
world_times: {maze: 1320, office: 1200, "gen:mixed": 300, "gen:mixed:size=1.5": 600}
seeds: 5
seed_start: 7000000
