# Unitree Go1 (MuJoCo Menagerie) following a velocity command under CPG control: 12 joint-space
# channels on the robot's own servos (kp 100), trot phase pattern (docs/go1.md). PPO for a 50 Hz
# quadruped on 2 cores: 16 envs x 256 steps = 4096 per rollout, minibatches of 1024, 5 epochs
# (gradient epochs take most of the wall time on 2 cores), gamma 0.97 (a horizon of about
# 0.7 s at 50 Hz), initial action noise std 0.37, normalised observations and rewards.
# The native vector env (vec_env batched) trains 2.1x as fast as dummy here (20k steps,
# OMP_NUM_THREADS=1: 15 s against 32 s). Untuned: configs/go1_raw.yaml trains the twin alike.
env_id: cpg_env/Go1-v0
env_kwargs:
  gait: trot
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
