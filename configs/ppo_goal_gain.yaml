# A learned choice of frontier (agents/goal_policy.py), as configs/ppo_goal_cheaper.yaml but
# shown two numbers more per candidate that explore_lite's rule does not weigh (features: gain):
# the unsensed fraction of the 10 cm disc around its goal cell (a next-best-view planner's
# information gain) and how far it is from the nearest other frontier group (a lone group left
# now is a trip back later): what the rule's numbers alone cannot tell it.
#   occgrid-train configs/ppo_goal_gain.yaml --seeds 0 1 2 --jobs 3 --out runs/ppo_goal_gain \
#       --no-progress-bar
# Differences from configs/ppo_goal_cheaper.yaml (marked 'differs'): features, out_dir.
env_id: agents.goal_policy:FrontierChoice-v0
env_kwargs:
  # The occgrid env it wraps: new 1.5 m layouts every reset, as the wheel policies trained on.
  env_id: OccGrid-Random-v0
  episode_steps: 6000
  world: {kind: mixed, size: 1.5, corridor_width: 0.15, clutter: 0.3}
  # The explore term sums to the coverage; a new contact costs 0.01.
  reward: {explore: 1.0, collision: -0.01, time: 0.0}
  # A choice at every replan (the frontier explorer's rhythm), which replaces the kept group
  # only by one no dearer.
  keep_goals: unless_cheaper
  # differs: rule (8 numbers per candidate).
  features: gain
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
# differs: runs/ppo_goal_cheaper.
out_dir: runs/ppo_goal_gain
progress_bar: true
device: cpu
torch_threads: 1
verbose: 1
