# The shipped policy given a map of where to go, grafted on (issue 13: in mazes the
# memoryless policy loops through the explored half with the unexplored half in view).
# ego_map gains ego_map_frontier's third channel, the path length along known free space from
# each pixel to the belief's nearest frontier (occgrid_env.observations.frontier_distance_bytes,
# from what the robot sensed, never the true map). Trained from scratch with that channel
# (configs/ppo_frontier.yaml) the policies did worse held out; here the shipped policy is the
# start: init_new_channels gives its ego_map convolution zero weights for the new channel, so
# the run starts acting exactly as the shipped policy and learns what the channel is worth.
# The rest is configs/ppo_own_map_finetune.yaml (its own map's images, no entropy bonus,
# learning rate 1e-4 decaying, 150k decisions), as the shipped policy was sharpened before
# (configs/bench/ppo_sharpened_heldout.yaml), so that the channel is the one difference.
#   occgrid-train configs/ppo_frontier_graft.yaml --seeds 3 4 5 --jobs 3 --no-progress-bar
#   occgrid-bench run --spec configs/bench/ppo_frontier_graft_heldout.yaml --jobs 2
# Measured (at d8b5ca0, 3 seeds side by side, 58 min on 2 cores; docs/ppo.md, "The shipped
# policy given a map of where to go, grafted on"): training coverage 97.9-99.0 %, but on the
# held-out spec 89.7 % pooled, 80 of 105 runs to 95 %, against the shipped policy's 98.8 %
# and 34 of 35: worse.
# Differences from configs/ppo_own_map_finetune.yaml (marked 'differs'): env_kwargs
# ego_map_frontier, init_from, init_new_channels, out_dir.
env_id: OccGrid-Random-v0
env_kwargs:
  observe_local_map: true
  observe_ego_map: true
  # differs: absent (false)
  ego_map_frontier: true
  # A new 1.5 m x 1.5 m layout (maze, rooms or both) at every reset: the size of the paper's
  # maze and office (so odometry x, y stay in range there), never their layouts.
  world: {kind: mixed, size: 1.5, corridor_width: 0.15, clutter: 0.3}
  # Explored cells sum to about 1 per world; a new contact with a wall costs 0.01.
  reward: {explore: 1.0, collision: -0.01, time: 0.0}
# The env's reward pays reward.explore times the true coverage gained (explored reachable
# space, from the true pose) plus its collision and time terms. An earlier env paid newly
# explored belief cells instead: the policy learned to push against walls, where the wheels
# turn, the estimated pose slides through the wall and the belief grid gains cells never seen
# (training return 1.0 for 0.42 coverage); the shipped policy was trained with a wrapper that
# paid the coverage gained, which the env's own reward now equals (to 1e-17).
# 600 s episodes, long enough to need more than the first rooms and to learn the end of an
# exploration, when what is left lies behind doors. Tried first with 300 s episodes and
# 300k decisions (24.9 min): 0.935 coverage of 5 validation layouts in 10 min against 0.986
# (0.827 of the office in 20 min, hardly above the random walk's 0.809).
max_episode_steps: 6000
# The policy decides every 4 env steps (0.4 s, up to 32 mm of travel): gamma 0.99 then looks
# about 3.2 m ahead instead of 0.8 m, and a simulated second costs 4 times fewer forward and
# backward passes. Step counts below (n_steps, total_timesteps, eval/checkpoint_freq) are in
# decisions. Tried first without it: the deterministic policy stopped still once the rooms near
# it were explored (0.47 coverage of 1.5 m worlds in 5 min; the random walk 0.48).
action_repeat: 4
# The policy chooses among 5 wheel commands: ahead, arcs left and right (7.8 cm radius), spins
# left and right at half speed (35 deg per decision). Tried first with continuous wheel speeds
# (the same config otherwise, 130k decisions): deterministic actions stood still for good in
# the maze after a minute (0.18 coverage of the maze in 22 min, the random walk 0.60): unsure
# whether to turn left or right, a Gaussian policy's mean action is the average, standing still.
wheel_actions: [[1.0, 1.0], [0.5, 1.0], [1.0, 0.5], [-0.5, 0.5], [0.5, -0.5]]
observation_keys: [sonar, odometry, local_map, ego_map]
n_envs: 2
# Both robots in one vector env (agents.training.vector), the same rollouts as a DummyVecEnv of
# the wrapped single envs (tested) without building the observations of the held steps:
# scripts/bench_training.py measured learn 1.09x the dummy path's env steps per CPU s here,
# and 0.97x per wall s in a later run on a loaded machine (docs/performance.md: within the run-to-run
# noise); worker processes (vec_env: subproc_vector) were 0.92x on these 2 shared cores.
# On a faster idle machine, each path warmed up: 0.88x per CPU s, 1.04x per wall s (docs/performance.md).
# Earlier, 1 process with 2 envs trained faster than 2 subprocesses (2 shared cores).
# as in ppo_own_map.yaml: the single envs' path (ppo_random.yaml: vector)
vec_env: dummy
# as in ppo_own_map.yaml: the own correlative map's images and pose (ppo_random.yaml: the env's)
own_map_observations: correlative
ppo:
  # 1e-4 decaying, no entropy bonus: the fine-tune's (ppo_own_map_finetune.yaml)
  learning_rate: 1.0e-4
  lr_schedule: linear
  n_steps: 512
  batch_size: 256
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  cnn_output_dim: 64
  net_arch: [64, 64]
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, clip_reward: 10.0}
# differs: runs/ppo_own_map/seed_{seed}/final_model.zip (the shipped policy for every seed:
# the seeds differ in their layouts and samples)
init_from: agents/policies/ppo_random.zip
# differs: absent (false)
init_new_channels: true
# 150k decisions on top, as the fine-tune
total_timesteps: 150000
seed: 0
eval_freq: 25000
n_eval_episodes: 3
checkpoint_freq: 25000
# differs: runs/ppo_own_map_finetune
out_dir: runs/ppo_frontier_graft
progress_bar: true
device: cpu
torch_threads: 1
verbose: 1
