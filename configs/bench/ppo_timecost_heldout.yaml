# A cost of time: the gamma-0.995 policy (agents/policies/ppo_gamma995.zip) fine-tuned 100k
# decisions more as configs/ppo_own_map_finetune.yaml does (no entropy bonus, its own map's
# images, gamma 0.995) with reward.time -5e-5 per env step (-0.3 over a 600 s episode), so that
# ending an exploration early (episodes end at 99 % coverage) is worth return, six
# fine-tuning seeds, deterministic, no stall recovery, each on its own map, beside value
# iteration: ppo_heldout.yaml's layouts, budgets and seeds (docs/ppo.md, "A cost of time").
#   occgrid-train configs/ppo_own_map_finetune.yaml --seeds 5 6 7 --jobs 3 \
#       --set init_from=agents/policies/ppo_gamma995.zip --set ppo.gamma=0.995 \
#       --set total_timesteps=100000 --set env_kwargs.reward.time=-5e-5 \
#       --out runs/ppo_timecost --no-progress-bar   # then --seeds 8 9 10, the same way
#   occgrid-bench run --spec configs/bench/ppo_timecost_heldout.yaml --out out/ppo_timecost --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_timecost/seed_5/final_model.zip, label: timecost-5,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_timecost/seed_6/final_model.zip, label: timecost-6,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_timecost/seed_7/final_model.zip, label: timecost-7,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_timecost/seed_8/final_model.zip, label: timecost-8,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_timecost/seed_9/final_model.zip, label: timecost-9,
     options: {stall_recovery: false}}
  - {name: ppo, path: runs/ppo_timecost/seed_10/final_model.zip, label: timecost-10,
     options: {stall_recovery: false}}
  - value_iteration
groups:
  timecost: [timecost-5, timecost-6, timecost-7, timecost-8, timecost-9, timecost-10]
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
