# Validation layouts for choosing a PPO run's checkpoint (agents.training.selection):
# procedural 1.5 m mazes (where the learned explorers stall) and mixed layouts, 10 min each,
# seeds that neither training (its layouts come from the env's own RNG) nor the held-out specs
# (configs/bench/ppo_heldout.yaml: 7000000 on; the fresh check 8100000 on) use.
#   python -m agents.training.selection runs/ppo_own_map/seed_0 --from 300000 --every 50000 \
#       --jobs 2 --out out/selection
worlds: ["gen:maze:size=1.5", "gen:mixed:size=1.5"]
seeds: 5
seed_start: 9000000
max_sim_time_s: 600
