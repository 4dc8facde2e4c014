# The shipped policy (agents/policies/ppo_random.zip): PPO on procedural layouts.
#   nice -n 10 occgrid-train configs/ppo_random.yaml --no-progress-bar
# The robot sees its sonar ring and a 64 x 64 cell (0.64 m) egocentric crop of its belief grid
# (heading up); the crop goes to a NatureCNN (128 features), sonar to VecNormalize.
env_id: OccGrid-Random-v0
env_kwargs:
  observe_local_map: true
  # A new 1 m x 1 m layout (maze, rooms or both) at every reset: never the evaluation worlds.
  world: {kind: mixed, size: 1.0, corridor_width: 0.15, clutter: 0.3}
  # Explored cells sum to about 1 per world; a new contact with a wall costs 0.01.
  reward: {explore: 1.0, collision: -0.01, time: 0.0}
# 100 s episodes (the registered 5 min): more layouts and start poses per step trained.
max_episode_steps: 1000
observation_keys: [sonar, local_map]
n_envs: 2
# Measured here (2 shared cores): 1 process with 2 envs trains faster than 2 subprocesses
# (the env steps at ~2,500/s; the gradient phase dominates). vec_env: auto picks subproc.
vec_env: dummy
ppo:
  learning_rate: 3.0e-4
  lr_schedule: linear
  n_steps: 1024
  batch_size: 256
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  log_std_init: -0.5
  cnn_output_dim: 128
  net_arch: [64, 64]
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, clip_reward: 10.0}
total_timesteps: 1000000
seed: 0
eval_freq: 50000
n_eval_episodes: 5
checkpoint_freq: 50000
out_dir: runs/ppo_random
progress_bar: true
device: cpu
torch_threads: 1
verbose: 1
