# The 5-joint swimmer under CPG control (position mode).
env_id: cpg_env/Swimmer5-v0
n_envs: 4
normalize: true
total_timesteps: 200000
ppo:
  n_steps: 1024
  batch_size: 256
  gamma: 0.9999
  gae_lambda: 0.98
  learning_rate: 6.0e-4
