# The shipped policy's config with a memory: sb3-contrib's RecurrentPPO (issue 13: the
# memoryless policy's argmax actions cycle, in mazes for good).
#   occgrid-train configs/ppo_recurrent.yaml --seeds 0 1 2 --jobs 2 --out runs/ppo_recurrent
# The same observations, features, heads, action repeat, wheel commands and hyperparameters
# as configs/ppo_random.yaml, with an LSTM of 64 units between the features and each head
# (algo: recurrent_ppo); the explorer carries its state from one decision to the next.
# Every key not marked 'differs' is configs/ppo_random.yaml's, whose comments say why (step
# counts are in decisions of 4 env steps), but for out_dir and progress_bar.
env_id: OccGrid-Random-v0
env_kwargs:
  observe_local_map: true
  observe_ego_map: true
  world: {kind: mixed, size: 1.5, corridor_width: 0.15, clutter: 0.3}
  reward: {explore: 1.0, collision: -0.01, time: 0.0}
max_episode_steps: 6000
action_repeat: 4
wheel_actions: [[1.0, 1.0], [0.5, 1.0], [1.0, 0.5], [-0.5, 0.5], [0.5, -0.5]]
observation_keys: [sonar, odometry, local_map, ego_map]
n_envs: 2
vec_env: vector
# differs: the LSTM policy (ppo_random.yaml: a memoryless ppo)
algo: recurrent_ppo
ppo:
  learning_rate: 3.0e-4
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
  cnn_output_dim: 64
  net_arch: [64, 64]
  # differs: the LSTM's units
  lstm_hidden_size: 64
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, clip_reward: 10.0}
total_timesteps: 600000
seed: 0
eval_freq: 20000
n_eval_episodes: 3
checkpoint_freq: 20000
out_dir: runs/ppo_recurrent
progress_bar: false
device: cpu
torch_threads: 1
verbose: 1
