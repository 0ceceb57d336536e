# Hopper-v5 under CPG control (position mode: PD servos at the CPG's targets, learned phase
# shifts on the chain thigh-leg-foot), with RL Zoo's Hopper PPO settings but log_std -1 (RL
# Zoo's -2), the winner of the first tuning trials (benchmarks/variants.yaml).
env_id: cpg_env/Hopper-v0
n_envs: 1
normalize: true
total_timesteps: 1000000
ppo:
  n_steps: 512
  batch_size: 32
  gamma: 0.999
  learning_rate: 9.80828e-5
  ent_coef: 0.00229519
  clip_range: 0.2
  n_epochs: 5
  gae_lambda: 0.99
  max_grad_norm: 0.7
  vf_coef: 0.835671
  policy_kwargs:
    log_std_init: -1
    ortho_init: false
    activation_fn: relu
    net_arch: {pi: [256, 256], vf: [256, 256]}
