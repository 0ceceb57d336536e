# Humanoid-v5 under CPG control (position mode: PD servos at the CPG's targets, learned phase
# shifts on the tree of hips, legs, arms and trunk), with the raw twin's PPO settings, untuned.
env_id: cpg_env/Humanoid-v0
n_envs: 1
normalize: true
total_timesteps: 1000000
ppo:
  n_steps: 512
  batch_size: 256
  gamma: 0.95
  learning_rate: 3.56987e-5
  ent_coef: 0.00238306
  clip_range: 0.3
  n_epochs: 5
  gae_lambda: 0.9
  max_grad_norm: 2.0
  vf_coef: 0.431892
  policy_kwargs:
    log_std_init: -2
    ortho_init: false
    activation_fn: relu
    net_arch: {pi: [256, 256], vf: [256, 256]}
