# PPO correcting a tracking law (wmr_gym.controllers.prior, docs/agents.md): the action
# applied is clip(a_kanayama + 0.3 a, -1, 1), the law with its tuned realistic gains.
# Otherwise as ppo.yml, in absolute action mode. Not the committed agents' recipe.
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
  prior: {law: kanayama, gains: realistic, scale: 0.3}
  env_kwargs:
    trajectory: random
    trajectory_kwargs: {reverse_prob: 0.25}
    conditions: [realistic, harsh]
    initial_error: large
    action_mode: absolute
    observation: {preview_steps: 3, preview_stride: 5, previous_action: true}
