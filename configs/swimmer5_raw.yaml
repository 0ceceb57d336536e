# Raw-action twin of the 5-joint swimmer. RL Zoo has no tuned PPO for it: the Swimmer one.
env_id: cpg_env/Swimmer5Raw-v0
n_envs: 4
normalize: true
total_timesteps: 1000000
ppo:
  n_steps: 1024
  batch_size: 256
  gamma: 0.9999
  gae_lambda: 0.98
  learning_rate: 6.0e-4
