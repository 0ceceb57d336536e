# HalfCheetah-v5 under CPG control (torque mode). PPO: RL Baselines3 Zoo's HalfCheetah set with
# a 5x larger learning rate and a larger initial action noise (the raw twin's best tuning trial
# at 200k, whose 1M results are variant raw_lr1e4_logstd_m1); faster CPG rates and a gait
# frequency of 1 to 8 Hz. With RL
# Zoo's settings unchanged, CPG-PPO stayed near its starting gait (1088 at 200k); with
# frequencies up to 4 Hz it learned slower and its policies pinned the frequency at 4 Hz
# (docs/benchmarks.md).
env_id: cpg_env/HalfCheetah-v0
env_kwargs:
  mu: 5.0
  a: 20.0
  frequency: {low: 1.0, high: 8.0}
n_envs: 1
normalize: true
total_timesteps: 1000000
ppo:
  n_steps: 512
  batch_size: 64
  gamma: 0.98
  learning_rate: 1.0e-4
  ent_coef: 0.000401762
  clip_range: 0.1
  n_epochs: 20
  gae_lambda: 0.92
  max_grad_norm: 0.8
  vf_coef: 0.58096
  policy_kwargs:
    log_std_init: -1
    ortho_init: false
    activation_fn: relu
    net_arch: {pi: [256, 256], vf: [256, 256]}
