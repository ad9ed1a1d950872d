# PPO correcting the feedforward (v_d, omega_d) alone, residual action mode: the recipe
# of the earlier pretrained agents (docs/agents.md), in plain rl-zoo3 format (no prior),
# on the realistic preset. The committed recipe is ppo.yml.
wmr_gym/UnicycleTracking-v0:
  n_envs: 64
  n_timesteps: !!float 1.2e7
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 256
  batch_size: 4096
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  learning_rate: lin_5e-4
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.5, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
  env_kwargs:
    trajectory: random
    trajectory_kwargs: {reverse_prob: 0.25}
    conditions: realistic
    initial_error: large
    action_mode: residual
    observation: {preview_steps: 3, preview_stride: 5, previous_action: true}

