# Unitree Go1 (MuJoCo Menagerie) following a velocity command, the joint-target twin: servo
# targets home + 0.5 rad x action on the robot's own servos (docs/go1.md). The PPO settings of
# configs/go1_cpg.yaml, for a like-for-like comparison: 16 envs x 256 steps = 4096 per rollout,
# minibatches of 1024, 5 epochs, gamma 0.97, initial action noise std 0.37 (0.18 rad of
# target), normalised observations and rewards. The native vector env trains 2.4x as fast as
# dummy here (20k steps, OMP_NUM_THREADS=1: 7 s against 17 s). Untuned.
env_id: cpg_env/Go1Raw-v0
n_envs: 16
vec_env: batched
normalize: true
total_timesteps: 1000000
eval: {freq: 50000, episodes: 5}
checkpoint_freq: 200000
ppo:
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  learning_rate: 3.0e-4
  gamma: 0.97
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs:
    log_std_init: -1
    net_arch: {pi: [256, 128], vf: [256, 128]}
