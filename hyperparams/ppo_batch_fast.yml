# PPO at the machine's speed on one native batch (`--vec batch`), in rsl_rl's (legged_gym's) shape:
# 256 robots x 32 steps = 8,192 samples an update, 5 epochs of 4 minibatches of 2,048 (legged_gym:
# 4,096 envs x 24 steps, 5 epochs, 4 minibatches). Against ppo_batch.yml (64 x 64, 10 epochs of
# 8 x 512) it makes half the gradient passes over each sample (5 instead of 10), in 4x larger
# minibatches (1 gradient step per 410 env steps instead of per 51), and amortises
# SB3's per-step collection loop over 4x more robots, so PPO runs closer to the env's own rate
# (benchmarks/results/training_throughput.md). The trade: fewer gradient steps per sample may need
# more env steps to learn the same; 32-step rollouts (0.32 s) lean on the critic's bootstrap (GAE) as
# legged_gym's 24 steps (0.48 s) do. Everything else is ppo.yml's.
# quadtrot train --hyperparams ppo_batch_fast.yml [--env-id QuadTrotJoystick-v0] ...
QuadTrot-v0:
  n_envs: 256
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True, gamma=0.99)"
  n_steps: 32
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-3.5, ortho_init=True, activation_fn=nn.ELU, net_arch=dict(pi=[128, 128], vf=[128, 128]))"

QuadTrotJoystick-v0:
  n_envs: 256
  n_timesteps: !!float 5e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True, gamma=0.99)"
  n_steps: 32
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-3.5, ortho_init=True, activation_fn=nn.ELU, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
