# Ant-v5 under CPG control (position mode, trot phase pattern), PPO as for the raw twin.
env_id: cpg_env/Ant-v0
env_kwargs:
  gait: trot
n_envs: 1
normalize: true
total_timesteps: 1000000
ppo: {}
