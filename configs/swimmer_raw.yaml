# Raw-action twin of Swimmer-v5 with RL Baselines3 Zoo's tuned PPO for Swimmer.
env_id: cpg_env/SwimmerRaw-v0
n_envs: 4
normalize: true
total_timesteps: 1000000
ppo:
  n_steps: 1024
  batch_size: 256
  gamma: 0.9999
  gae_lambda: 0.98
  learning_rate: 6.0e-4
