# Raw-action twin of Humanoid-v5 (actions normalised to [-1, 1]): RL Baselines3 Zoo's tuned PPO
# for Humanoid (its budget is 10M steps; the benchmarks here stop at 1M), untuned here.
env_id: cpg_env/HumanoidRaw-v0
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
