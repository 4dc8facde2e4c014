# Fine-tuning the shipped policy on procedural mazes (issue 13: it stalls in the built-in maze).
#   occgrid-train configs/ppo_finetune_maze.yaml --seeds 0 1 2 --jobs 2 --out runs/ppo_finetune_maze
# Starts from agents/policies/ppo_random.zip (init_from: its weights and VecNormalize statistics;
# the path is relative to where the command runs) and trains on 1.5 m procedural mazes (never
# the built-in maze) with today's odometry, with a smaller step and entropy bonus than the first
# run, so that the argmax actions the explorer takes come closer to the sampled ones training
# scores.
# Measured (at 50ae1b0, 3 seeds side by side, 16-18 min each on the 2 shared cores): training
# coverage 95.2 +- 2.1 % over the last 20 episodes, but acting deterministically without the
# stall recovery every seed did worse than the shipped policy on the validation layouts
# (configs/bench/ppo_validation.yaml on gen:maze:size=1.5 and gen:mixed:size=1.5, seeds
# 9000000-9000004: mean coverage 83.8, 81.4 and 94.4 % against 95.2 %; reached 95 % in 4, 5
# and 8 of 10 runs against 8). Sampled actions explore well; the argmax of the same policy
# still cycles, and fewer samples with less entropy did not teach it otherwise.
# Every key not marked 'differs' is configs/ppo_random.yaml's, whose comments say why (step
# counts are in decisions of 4 env steps), but for eval_freq and checkpoint_freq (a third of
# the run), out_dir and progress_bar.
env_id: OccGrid-Random-v0
env_kwargs:
  observe_local_map: true
  observe_ego_map: true
  # differs: mazes only (ppo_random.yaml: kind mixed)
  world: {kind: maze, size: 1.5, corridor_width: 0.15, clutter: 0.3}
  reward: {explore: 1.0, collision: -0.01, time: 0.0}
max_episode_steps: 6000
action_repeat: 4
wheel_actions: [[1.0, 1.0], [0.5, 1.0], [1.0, 0.5], [-0.5, 0.5], [0.5, -0.5]]
observation_keys: [sonar, odometry, local_map, ego_map]
n_envs: 2
vec_env: vector
ppo:
  # differs: 3.0e-4 there
  learning_rate: 1.0e-4
  lr_schedule: linear
  n_steps: 512
  batch_size: 256
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  # differs: 0.01 there
  ent_coef: 0.003
  vf_coef: 0.5
  max_grad_norm: 0.5
  cnn_output_dim: 64
  net_arch: [64, 64]
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, clip_reward: 10.0}
# differs: starts from the shipped policy; 75k decisions (600k there)
init_from: agents/policies/ppo_random.zip
total_timesteps: 75000
seed: 0
eval_freq: 25000
n_eval_episodes: 3
checkpoint_freq: 25000
out_dir: runs/ppo_finetune_maze
progress_bar: false
device: cpu
torch_threads: 1
verbose: 1
