# rl-zoo3 hyperparameters (keyed by env id), the same as configs/ppo_random.yaml / ppo_tiny.yaml:
#   python -m agents.training.zoo --algo ppo --env OccGrid-Random-v0 --gym-packages occgrid_env \
#       --conf-file configs/rl_zoo3_ppo.yml     # the vector env; rl_zoo3.train: --vec-env dummy
# max_episode_steps goes in env_kwargs (gymnasium.make's own TimeLimit, under SB3's Monitor):
# a TimeLimit in env_wrapper sits over the Monitor, which then logs none of the episodes it
# truncates, and cannot lengthen the registered limit under it (Random: 3,000 steps).
# Each map image (local_map, ego_map) goes to its own SB3 NatureCNN (MultiInputPolicy's
# CombinedExtractor, 64 features); VecNormalize normalises the vector keys only.
# tests/test_ppo.py checks that these entries match the occgrid-train configs. A result loads with
#   agents.make_explorer("ppo", env, path="logs/ppo/OccGrid-Random-v0_1/OccGrid-Random-v0.zip",
#       action_repeat=4,
#       wheel_actions=[[1.0, 1.0], [0.5, 1.0], [1.0, 0.5], [-0.5, 0.5], [0.5, -0.5]])
# (PPOExplorer finds the run's OccGrid-Random-v0/vecnormalize.pkl beside it; rl-zoo3 does not
# save the action repeat or the wheel commands in the model, so pass them).
OccGrid-Random-v0:
  n_envs: 2
  n_timesteps: !!float 6e5
  policy: MultiInputPolicy
  env_kwargs:
    observe_local_map: true
    observe_ego_map: true
    world: {kind: mixed, size: 1.5, corridor_width: 0.15, clutter: 0.3}
    reward: {explore: 1.0, collision: -0.01, time: 0.0}
    max_episode_steps: 6000
  env_wrapper:
    - gymnasium.wrappers.FilterObservation:
        filter_keys: [sonar, odometry, local_map, ego_map]
    - agents.ppo.DiscreteWheels:
        actions: [[1.0, 1.0], [0.5, 1.0], [1.0, 0.5], [-0.5, 0.5], [0.5, -0.5]]
    - agents.ppo.ActionRepeat:
        repeat: 4
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0, clip_reward=10.0, norm_obs_keys=['sonar', 'odometry'])"
  learning_rate: lin_3e-4
  n_steps: 512
  batch_size: 256
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[64, 64], features_extractor_kwargs=dict(cnn_output_dim=64))"

OccGrid-Tiny-v0:
  n_envs: 2
  n_timesteps: 2048
  policy: MultiInputPolicy
  env_kwargs:
    observe_local_map: true
    reward: {explore: 1.0, collision: -0.01, time: 0.0}
    max_episode_steps: 200
  env_wrapper:
    - gymnasium.wrappers.FilterObservation:
        filter_keys: [sonar, odometry, local_map]
  normalize: "dict(norm_obs=True, norm_reward=True, norm_obs_keys=['sonar', 'odometry'])"
  learning_rate: !!float 3e-4
  n_steps: 128
  batch_size: 128
  n_epochs: 2
  gamma: 0.99
  policy_kwargs: "dict(net_arch=[32], features_extractor_kwargs=dict(cnn_output_dim=32))"
