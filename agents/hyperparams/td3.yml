# TD3 (rl-zoo3 format); same task as ppo.yml.
wmr_gym/UnicycleTracking-v0:
  n_envs: 4
  n_timesteps: !!float 6e5
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 1e-3
  buffer_size: 300000
  batch_size: 256
  gamma: 0.98
  train_freq: 4
  gradient_steps: 4
  learning_starts: 5000
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[256, 256])"
  env_kwargs:
    trajectory: random
    trajectory_kwargs: {reverse_prob: 0.25}
    conditions: realistic
    initial_error: large
    action_mode: residual
    observation: {preview_steps: 3, preview_stride: 5, previous_action: true}
