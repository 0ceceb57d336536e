# Raw-action twin of Walker2d-v5: RL Baselines3 Zoo's tuned PPO for Walker2d (published: 3479
# at 1M steps on Walker2d-v3) with an initial action noise of log_std -1 (SB3's default 0):
# the winner of the first tuning trials (benchmarks/variants.yaml).
env_id: cpg_env/Walker2dRaw-v0
n_envs: 1
normalize: true
total_timesteps: 1000000
ppo:
  n_steps: 512
  batch_size: 32
  gamma: 0.99
  learning_rate: 5.05041e-5
  ent_coef: 0.000585045
  clip_range: 0.1
  n_epochs: 20
  gae_lambda: 0.95
  max_grad_norm: 1.0
  vf_coef: 0.871923
  policy_kwargs:
    log_std_init: -1
