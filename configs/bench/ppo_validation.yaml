# Choosing between PPO checkpoints: coverage of 5 procedural 1.5 m layouts after 10 min,
# seeds that neither training nor configs/bench/ppo_eval.yaml uses. Pass the candidate:
#   occgrid-bench run --spec configs/bench/ppo_validation.yaml \
#       --explorers ppo:runs/x/best_model.zip --out out/validation
explorers: [ppo]
worlds: ["gen:mixed:size=1.5"]
seeds: 5
seed_start: 9000000
max_sim_time_s: 600
