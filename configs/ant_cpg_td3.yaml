# Ant-v5 under CPG control (the ant_cpg arm's env) trained with TD3 at RL Baselines3 Zoo's
# MuJoCo settings: learning rate 1e-3, Gaussian action noise 0.1, policy delay 2, 256x2
# networks, 10000 random warm-up steps.
env_id: cpg_env/Ant-v0
env_kwargs:
  gait: trot
  kp: 150.0
  kd: 10.0
algo: td3
n_envs: 1
normalize: false
total_timesteps: 200000
eval: {freq: 10000, episodes: 5}
td3:
  learning_starts: 10000
  action_noise: {sigma: 0.1}
