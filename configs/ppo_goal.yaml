# A learned choice of frontier (agents/goal_policy.py), first stage: at every replan of the
# frontier explorer (each 1 s, and when its goal is reached) the policy picks one of the 4
# cheapest frontier groups by explore_lite's rule, from 8 numbers per group (path length, size,
# bearing, ...); the frontier explorer's planner drives there on its own correlative map.
# Action 0 every time is the frontier explorer itself. Active Neural SLAM's split (a learned
# global policy, a classical planner), with the choice as small as it can be. The second stage,
# configs/ppo_goal_keep.yaml, goes on from these models keeping each choice until it is
# reached or gone (what the shipped `ppo_goal` explorer does).
#   occgrid-train configs/ppo_goal.yaml --seeds 0 1 2 --jobs 3 --out runs/ppo_goal --no-progress-bar
env_id: agents.goal_policy:FrontierChoice-v0
env_kwargs:
  # The occgrid env it wraps: new 1.5 m layouts every reset, as the wheel policies trained on.
  env_id: OccGrid-Random-v0
  episode_steps: 6000
  world: {kind: mixed, size: 1.5, corridor_width: 0.15, clutter: 0.3}
  # The explore term sums to the coverage; a new contact costs 0.01.
  reward: {explore: 1.0, collision: -0.01, time: 0.0}
  # A choice at every replan (the frontier explorer's rhythm).
  keep_goals: false
observation_keys: [candidates]
n_envs: 2
# One process; the frontier planner is what costs (the policy is a small MLP).
vec_env: dummy
ppo:
  learning_rate: 3.0e-4
  lr_schedule: linear
  # Decisions (one per replan, about 1 s): 1,024 of 2 robots per update.
  n_steps: 512
  batch_size: 128
  n_epochs: 10
  # About 1 s per decision: 0.98 looks about 50 s ahead.
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  net_arch: [64, 64]
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, clip_reward: 10.0}
total_timesteps: 100000
seed: 0
eval_freq: 25000
n_eval_episodes: 3
checkpoint_freq: 25000
out_dir: runs/ppo_goal
progress_bar: true
device: cpu
torch_threads: 1
verbose: 1
