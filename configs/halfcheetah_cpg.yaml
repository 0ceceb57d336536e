# HalfCheetah-v5 under CPG control, in position mode: PD servos track the CPG's joint targets
# (kp 1.6x the joint stiffness, the best gains of the open-loop search; kd a tenth of kp). It
# replaced torque mode (variant cpg_torque) after the 1M runs, by the rule that chose the raw
# twin's config again: the higher mean return at 1M on the benchmark seeds (4046 against 3536,
# seeds 0-2). Torque-mode policies turned the cheetah over in most episodes; position mode
# never did (docs/benchmarks.md).
# PPO: RL Baselines3 Zoo's HalfCheetah set with a 5x larger learning rate and a larger initial
# action noise (the raw twin's best tuning trial at 200k); faster CPG rates and a gait frequency
# of 1 to 8 Hz.
env_id: cpg_env/HalfCheetah-v0
env_kwargs:
  mu: 5.0
  a: 20.0
  frequency: {low: 1.0, high: 8.0}
  mode: position
  kp: [388, 291, 194, 291, 194, 97]
  kd: [38.8, 29.1, 19.4, 29.1, 19.4, 9.7]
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
