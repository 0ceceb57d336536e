# Raw-action twin of Ant-v5. RL Baselines3 Zoo's Ant PPO (normalised SB3 defaults) collapses on
# Ant-v5 (239 at 1M steps, seed 0): with unit initial action noise the control cost outweighs
# the reward for staying up, and PPO learns to fall early. Of five tuning trials (200k steps,
# seed 100; benchmarks/results/tuning.jsonl) a smaller learning rate and a much smaller initial
# noise did best (lr 1e-4 with log_std -2: 2425; with log_std -1: 1378).
env_id: cpg_env/AntRaw-v0
n_envs: 1
normalize: true
total_timesteps: 1000000
ppo:
  learning_rate: 1.0e-4
  policy_kwargs:
    log_std_init: -2
