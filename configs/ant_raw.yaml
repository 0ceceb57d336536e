# Raw-action twin of Ant-v5 with RL Baselines3 Zoo's PPO for Ant (normalised, SB3 defaults).
env_id: cpg_env/AntRaw-v0
n_envs: 1
normalize: true
total_timesteps: 1000000
ppo: {}
