# PPO on the native vector env: the committed agents' recipe (docs/agents.md). The
# policy corrects the nonlinear (Lyapunov) law (prior, wmr_gym.controllers.prior): with
# the tuned gains of the preset each robot runs under, but with its default gains under
# harsh conditions (harsh beaten sooner and a lower harsh IQM; docs/agents.md, *The
# prior's gains*). The action applied is clip(a_law + 1.0 a, -1, 1). It trains on all
# three presets; the observation adds a preview of 3 future reference poses (not the
# previous action). The reward's smoothness term (w_s 0.3, full at a normalized change
# of 0.5 per period) keeps the commands within twice the best law's roughness
# (docs/agents.md). The network's mean-action layer starts at zero, so the untrained
# agent is its law (zero_action_init). rl-zoo3 knows neither `prior` nor
# `zero_action_init`: ppo_feedforward.yml is the plain rl-zoo3 file.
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
  prior: {law: nonlinear, gains: {ideal: ideal, realistic: realistic, harsh: null}, scale: 1.0}
  zero_action_init: true
  env_kwargs:
    trajectory: random
    trajectory_kwargs: {reverse_prob: 0.25}
    conditions: [ideal, realistic, harsh]
    initial_error: large
    action_mode: absolute
    observation: {preview_steps: 3, preview_stride: 5}
    reward: {smoothness_weight: 0.3, smoothness_scale: 0.5}

# PPO on the posture task (absolute actions), correcting the two-direction polar law
# with the tuned gains of the preset each robot runs under (prior; the network is told
# the preset and its action layer starts at zero, so a new run drives as the tuned law):
# the observation adds the previous action; goals anywhere within 0.5-2 m, any heading
# (the "any" distribution), under all three presets.
wmr_gym/UnicyclePosture-v0:
  n_envs: 64
  n_timesteps: !!float 1.2e7
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 256
  batch_size: 4096
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  learning_rate: lin_3e-4
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.5, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
  prior: {law: polar_2dir, gains: per_preset, scale: 0.3, observe_preset: true}
  zero_action_init: true
  env_kwargs:
    goals: any
    conditions: [ideal, realistic, harsh]
    observation: {previous_action: true}
