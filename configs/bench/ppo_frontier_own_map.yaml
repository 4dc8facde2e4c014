# ppo_frontier_heldout.yaml with every policy on its own map (mapper_kind: correlative: the
# correlative mapper value iteration plans on, with the heading from rectilinear walls; the
# policy sees that map's images around the corrected pose; not retrained). Value iteration's
# and the env-map rows are in ppo_frontier_heldout.yaml's run: same layouts and seeds.
#   occgrid-train configs/ppo_frontier.yaml --seeds 0 1 2 --jobs 3 --out runs/ppo_frontier
#   occgrid-bench run --spec configs/bench/ppo_frontier_own_map.yaml --out out/ppo_frontier_own_map --jobs 2
explorers:
  - {name: ppo, path: runs/ppo_frontier/seed_0/final_model.zip, label: frontier-seed0,
     options: {stall_recovery: false, mapper_kind: correlative}}
  - {name: ppo, path: runs/ppo_frontier/seed_1/final_model.zip, label: frontier-seed1,
     options: {stall_recovery: false, mapper_kind: correlative}}
  - {name: ppo, path: runs/ppo_frontier/seed_2/final_model.zip, label: frontier-seed2,
     options: {stall_recovery: false, mapper_kind: correlative}}
  - ppo@stall_recovery=false@mapper_kind=correlative
groups:
  frontier: [frontier-seed0, frontier-seed1, frontier-seed2]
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
