# Swimmer-v5 under CPG control (position mode, see the action tables of docs/robots.md).
# Offsets fixed at 0 (the swimmer is symmetric; fewer actions learn faster); PPO as RL Zoo's
# Swimmer set but with a smaller initial action noise, gamma 0.995, gae_lambda 0.95 and 20
# epochs, which learned fastest of the variants tried (docs/benchmarks.md).
# Amplitudes up to the joints' range (100 degrees, 1.75 rad): with the robot's default range (to
# 1.5 rad) the policies held the first joint at the top of it (tuning trial cpg_amplitude175).
env_id: cpg_env/Swimmer-v0
env_kwargs:
  offset: 0.0
  amplitude: {low: 0.0, high: 1.75}
n_envs: 4
normalize: true
total_timesteps: 200000
ppo:
  n_steps: 1024
  batch_size: 256
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 20
  learning_rate: 6.0e-4
  policy_kwargs:
    log_std_init: -0.5
