# Raw-action twin of HalfCheetah-v5: RL Baselines3 Zoo's tuned PPO for HalfCheetah. The best
# of 9 tuning trials at 200k steps (a 5x larger learning rate with log_std -1: 4396 against
# 3521 for these settings) was the config for a while, but at 1M steps it reached 3110 (mean of
# 3 seeds), short of the published 5000, and these settings 5843: they are the raw config
# again, because the raw arm must be at published strength at 1M (docs/benchmarks.md). The
# earlier config's results are variant raw_lr1e4_logstd_m1.
env_id: cpg_env/HalfCheetahRaw-v0
n_envs: 1
normalize: true
total_timesteps: 1000000
ppo:
  n_steps: 512
  batch_size: 64
  gamma: 0.98
  learning_rate: 2.0633e-5
  ent_coef: 0.000401762
  clip_range: 0.1
  n_epochs: 20
  gae_lambda: 0.92
  max_grad_norm: 0.8
  vf_coef: 0.58096
  policy_kwargs:
    log_std_init: -2
    ortho_init: false
    activation_fn: relu
    net_arch: {pi: [256, 256], vf: [256, 256]}
