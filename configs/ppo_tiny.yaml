# A tiny PPO run for tests and smoke checks: seconds on one CPU core.
#   occgrid-train configs/ppo_tiny.yaml --out runs/tiny
env_id: OccGrid-Tiny-v0
env_kwargs:
  observe_local_map: true
  reward: {explore: 1.0, collision: -0.01, time: 0.0}
max_episode_steps: 200
observation_keys: [sonar, odometry, local_map]
n_envs: 2
vec_env: dummy
ppo:
  learning_rate: 3.0e-4
  n_steps: 128
  batch_size: 128
  n_epochs: 2
  gamma: 0.99
  cnn_output_dim: 32
  net_arch: [32]
normalize: {norm_obs: true, norm_reward: true}
total_timesteps: 2048
seed: 0
eval_freq: 1024
n_eval_episodes: 1
checkpoint_freq: 1024
out_dir: runs/ppo_tiny
progress_bar: false
verbose: 0
