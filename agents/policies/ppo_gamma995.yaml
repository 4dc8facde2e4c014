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
explorer_mapper_kind: null
own_map_observations: correlative
observation_keys:
- sonar
- odometry
- local_map
- ego_map
n_envs: 2
vec_env: dummy
vec_workers: null
algo: ppo
ppo:
  learning_rate: 0.0001
  lr_schedule: linear
  n_steps: 512
  batch_size: 256
  n_epochs: 4
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  ent_schedule: constant
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  log_std_init: 0.0
  cnn_output_dim: 64
  net_arch:
  - 64
  - 64
  lstm_hidden_size: 64
normalize:
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
curriculum: []
init_from: agents/policies/ppo_random.zip
total_timesteps: 150000
seed: 5
eval_freq: 25000
n_eval_episodes: 3
checkpoint_freq: 25000
out_dir: runs/ppo_gamma995/seed_5
progress_bar: false
device: cpu
torch_threads: 1
verbose: 1
