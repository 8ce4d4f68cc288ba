# The learning-rate trial (README.md beside this file): hyperparams/ppo_batch.yml, the shipped
# agents' recipe, with rl-zoo3's linear schedule, learning_rate: lin_3e-4 (3e-4 falling to 0 over the
# run's steps), instead of a constant 3e-4. Not shipped.
QuadTrot-v0:
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True, gamma=0.99)"
  n_steps: 64
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-3.5, ortho_init=True, activation_fn=nn.ELU, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
