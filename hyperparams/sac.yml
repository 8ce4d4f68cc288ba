# rl-zoo3 format (https://github.com/DLR-RM/rl-baselines3-zoo): one entry per env id.
# Used by `quadtrot train --algo sac`; env kwargs (scenario, base_policy) are given with --env-kwargs.
QuadTrot-v0:
  n_envs: 1
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(log_std_init=-3.0, net_arch=[256, 256])"

# The joystick task (quadtrot train --env-id QuadTrotJoystick-v0): the settings above, not tuned
# for it, with a longer budget for commands that change every 4 s.
QuadTrotJoystick-v0:
  n_envs: 1
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(log_std_init=-3.0, net_arch=[256, 256])"
