# Walker2d-v5 under CPG control (position mode, learned phase shifts on the tree of both legs),
# with RL Zoo's Walker2d PPO settings. Offsets settle 8x faster than the amplitudes (b 80 per s,
# a 10): the winner of the first tuning trials (benchmarks/variants.yaml).
env_id: cpg_env/Walker2d-v0
env_kwargs:
  b: 80.0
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
