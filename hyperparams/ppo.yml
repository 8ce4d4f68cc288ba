# rl-zoo3 format (https://github.com/DLR-RM/rl-baselines3-zoo): one entry per env id.
# Used by `quadtrot train --algo ppo`; env kwargs (scenario, base_policy) are given with --env-kwargs.
QuadTrot-v0:
  n_envs: 2
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True, gamma=0.99)"
  n_steps: 2048
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-3.5, ortho_init=True, activation_fn=nn.ELU, net_arch=dict(pi=[128, 128], vf=[128, 128]))"

# The joystick task (quadtrot train --env-id QuadTrotJoystick-v0): the settings above, not tuned
# for it, with a longer budget for commands that change every 4 s.
QuadTrotJoystick-v0:
  n_envs: 2
  n_timesteps: !!float 5e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True, gamma=0.99)"
  n_steps: 2048
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-3.5, ortho_init=True, activation_fn=nn.ELU, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
