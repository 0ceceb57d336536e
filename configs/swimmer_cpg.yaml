# Swimmer-v5 under CPG control (position mode, see README's action tables).
env_id: cpg_env/Swimmer-v0
n_envs: 4
normalize: true
total_timesteps: 200000
ppo:
  n_steps: 1024
  batch_size: 256
  gamma: 0.9999
  gae_lambda: 0.98
  learning_rate: 6.0e-4
