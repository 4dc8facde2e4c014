env_id: OccGrid-Random-v0
env_kwargs:
  observe_local_map: true
  observe_ego_map: true
  world:
    kind: mixed
    size: 1.5
    corridor_width: 0.15
    clutter: 0.3
  reward:
    explore: 1.0
    collision: -0.01
    time: 0.0
max_episode_steps: 6000
# (trained with explore_reward: coverage, a wrapper whose reward the env's own now equals;
# the option is gone)
action_repeat: 4
wheel_actions:
- - 1.0
  - 1.0
- - 0.5
  - 1.0
- - 1.0
  - 0.5
- - -0.5
  - 0.5
- - 0.5
  - -0.5
observation_keys:
- sonar
- odometry
- local_map
- ego_map
n_envs: 2
vec_env: dummy
ppo:
  learning_rate: 0.0003
  lr_schedule: linear
  n_steps: 512
  batch_size: 256
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  log_std_init: 0.0
  cnn_output_dim: 64
  net_arch:
  - 64
  - 64
normalize:
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
curriculum: []
total_timesteps: 600000
seed: 0
eval_freq: 20000
n_eval_episodes: 3
checkpoint_freq: 20000
out_dir: runs/ppo_random
progress_bar: false
device: cpu
torch_threads: 1
verbose: 1
