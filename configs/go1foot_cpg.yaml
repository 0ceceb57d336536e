# Unitree Go1 (MuJoCo Menagerie) following a velocity command under the foot-space CPG of CPG-RL
# (docs/foot_space.md): 4 oscillators, amplitude and frequency per leg, trot phase pattern, foot
# trajectories through the legs' IK into the robot's own servos. The PPO settings of
# configs/go1_cpg.yaml, untuned, with the same 4096 steps per rollout as 4 envs x 1024 steps,
# through the native vector env (1.9x as fast as 4 dummy envs; the study's runs began on those).
env_id: cpg_env/Go1Foot-v0
env_kwargs:
  gait: trot
n_envs: 4
vec_env: batched
normalize: true
total_timesteps: 1000000
eval: {freq: 50000, episodes: 5}
checkpoint_freq: 200000
ppo:
  n_steps: 1024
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
