# Raw-action twin of Ant-v5 (the ant_raw arm's env) trained with SAC at
# RL Baselines3 Zoo's MuJoCo settings (SB3's defaults: learning rate 3e-4, batch 256,
# tau 0.005, one gradient step per env step, automatic entropy; 256x2 networks; 10000 random
# warm-up steps, as the Zoo's Ant). No observation normalisation, as the Zoo's SAC runs.
env_id: cpg_env/AntRaw-v0
algo: sac
n_envs: 1
normalize: false
total_timesteps: 200000
eval: {freq: 10000, episodes: 5}
sac:
  learning_starts: 10000
