# A learned choice of frontier (agents/goal_policy.py), second stage: each seed of
# configs/ppo_goal.yaml goes on from its own model with each choice kept until its group is
# reached or gone (agents.goal_policy.CommittedFrontierExplorer), as the shipped `ppo_goal`
# explorer acts: a deterministic choice made again every second can alternate between two
# groups for good (the first stage's validation pick did, in a fresh 1.5 m maze), one kept
# cannot. From scratch this stage starts badly (random choices kept for up to 30 s each:
# 0.5-0.8 coverage of 600 s episodes, 13 decisions/s), so it starts from the first stage.
#   occgrid-train configs/ppo_goal.yaml --seeds 0 1 2 --jobs 3 --out runs/ppo_goal --no-progress-bar
#   occgrid-train configs/ppo_goal_keep.yaml --seeds 0 1 2 --jobs 3 --out runs/ppo_goal_keep \
#       --no-progress-bar
# Differences from configs/ppo_goal.yaml (marked 'differs'): keep_goals, n_steps, gamma's
# comment, init_from, total_timesteps, eval_freq, checkpoint_freq, out_dir.
env_id: agents.goal_policy:FrontierChoice-v0
env_kwargs:
  # The occgrid env it wraps: new 1.5 m layouts every reset, as the wheel policies trained on.
  env_id: OccGrid-Random-v0
  episode_steps: 6000
  world: {kind: mixed, size: 1.5, corridor_width: 0.15, clutter: 0.3}
  # The explore term sums to the coverage; a new contact costs 0.01.
  reward: {explore: 1.0, collision: -0.01, time: 0.0}
  # differs: false. A choice only when no goal is kept.
  keep_goals: true
observation_keys: [candidates]
n_envs: 2
# One process; the frontier planner is what costs (the policy is a small MLP).
vec_env: dummy
ppo:
  learning_rate: 3.0e-4
  lr_schedule: linear
  # differs: 512. Decisions (one per goal, about 2 s apart): 512 of 2 robots per update.
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  # About 2 s per decision: 0.98 looks about 100 s ahead.
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  net_arch: [64, 64]
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, clip_reward: 10.0}
# differs: each seed's first-stage model ({seed}: the run's seed)
init_from: runs/ppo_goal/seed_{seed}/final_model.zip
# differs: 100000
total_timesteps: 30000
seed: 0
# differs: 25000
eval_freq: 10000
n_eval_episodes: 3
# differs: 25000
checkpoint_freq: 10000
# differs: runs/ppo_goal
out_dir: runs/ppo_goal_keep
progress_bar: true
device: cpu
torch_threads: 1
verbose: 1
