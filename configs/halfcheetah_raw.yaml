# Raw-action twin of HalfCheetah-v5. RL Baselines3 Zoo's tuned PPO for HalfCheetah with a 5x
# larger learning rate and a larger initial action noise: the best of 5 tuning trials (4396 at
# 200k steps, against 3521 for RL Zoo's settings unchanged; docs/benchmarks.md). The same PPO
# settings as configs/halfcheetah_cpg.yaml.
env_id: cpg_env/HalfCheetahRaw-v0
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
