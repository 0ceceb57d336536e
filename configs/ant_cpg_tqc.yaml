# Ant-v5 under CPG control (the ant_cpg arm's env) trained with TQC (Kuznetsov et al. 2020,
# sb3-contrib) at RL Baselines3 Zoo's MuJoCo settings: SAC's, 2 critics of 25 quantiles with
# the top 2 per critic dropped, 10000 random warm-up steps.
env_id: cpg_env/Ant-v0
env_kwargs:
  gait: trot
  kp: 150.0
  kd: 10.0
algo: tqc
n_envs: 1
normalize: false
total_timesteps: 200000
eval: {freq: 10000, episodes: 5}
tqc:
  learning_starts: 10000
  top_quantiles_to_drop_per_net: 2
