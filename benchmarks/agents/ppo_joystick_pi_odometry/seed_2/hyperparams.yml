QuadTrotJoystick-v0:
  n_envs: 256
  n_timesteps: 12058624
  policy: MlpPolicy
  normalize: dict(norm_obs=True, norm_reward=True, gamma=0.99)
  n_steps: 32
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: dict(log_std_init=-3.5, ortho_init=True, activation_fn=nn.ELU, net_arch=dict(pi=[128,
    128], vf=[128, 128]))
