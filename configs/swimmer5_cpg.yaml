# the 5-joint swimmer under CPG control (position mode, see the action tables of docs/robots.md).
# Offsets fixed at 0 (the swimmer is symmetric; fewer actions learn faster); PPO as RL Zoo's
# Swimmer set but with a smaller initial action noise, gamma 0.995, gae_lambda 0.95 and 20
# epochs, which learned fastest of the variants tried (docs/benchmarks.md).
env_id: cpg_env/Swimmer5-v0
env_kwargs:
  offset: 0.0
n_envs: 4
normalize: true
total_timesteps: 200000
ppo:
  n_steps: 1024
  batch_size: 256
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 20
  learning_rate: 6.0e-4
  policy_kwargs:
    log_std_init: -0.5
