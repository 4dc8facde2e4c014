# The fine-tuned own-map seeds of ppo_own_map_finetune_heldout.yaml, their own map's
# filter started from the robot's bench calibration (odometry_calibration: bench, as the
# planning explorers' own maps are; agents.calibration) instead of the online calibration
# they were trained with; the same layouts, budgets and seeds.
#   occgrid-bench run --spec configs/bench/ppo_own_map_finetune_bench_heldout.yaml \
#       --out out/ppo_own_map_finetune_bench --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_own_map_finetune/seed_0/final_model.zip, label: own-map-finetuned-bench0,
     options: {stall_recovery: false, odometry_calibration: bench}}
  - {name: ppo, path: runs/ppo_own_map_finetune/seed_1/final_model.zip, label: own-map-finetuned-bench1,
     options: {stall_recovery: false, odometry_calibration: bench}}
  - {name: ppo, path: runs/ppo_own_map_finetune/seed_2/final_model.zip, label: own-map-finetuned-bench2,
     options: {stall_recovery: false, odometry_calibration: bench}}
groups:
  own-map-finetuned-bench: [own-map-finetuned-bench0, own-map-finetuned-bench1, own-map-finetuned-bench2]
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
