env_id: agents.goal_policy:FrontierChoice-v0
env_kwargs:
  env_id: OccGrid-Random-v0
  episode_steps: 6000
  world:
    kind: mixed
    size: 1.5
    corridor_width: 0.15
    clutter: 0.3
  reward:
    explore: 1.0
    collision: -0.01
    time: 0.0
  keep_goals: unless_cheaper
max_episode_steps: null
action_repeat: 1
wheel_actions: null
explorer_mapper_kind: null
own_map_observations: null
observation_keys:
- candidates
n_envs: 2
vec_env: dummy
vec_workers: null
algo: ppo
ppo:
  learning_rate: 0.0003
  lr_schedule: linear
  n_steps: 512
  batch_size: 128
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  ent_schedule: constant
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  log_std_init: 0.0
  cnn_output_dim: 128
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
init_from: null
init_new_channels: false
total_timesteps: 100000
seed: 3
eval_freq: 25000
n_eval_episodes: 3
checkpoint_freq: 25000
out_dir: runs/ppo_goal_cheaper/seed_3
progress_bar: false
device: cpu
torch_threads: 1
verbose: 1
