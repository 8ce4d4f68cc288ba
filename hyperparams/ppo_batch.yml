# hyperparams/ppo.yml's QuadTrot-v0 entry on one native batch of 64 robots (`--vec batch`):
# 64 robots x 64 steps per rollout give the same 4,096 samples per update as 2 envs x 2,048 steps,
# collected about 4x faster (benchmarks/results/training_throughput.md). Used for the shipped
# ppo_residual_push agents: quadtrot train --hyperparams hyperparams/ppo_batch.yml ...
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
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-3.5, ortho_init=True, activation_fn=nn.ELU, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
