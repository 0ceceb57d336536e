# Unitree Go1 (MuJoCo Menagerie) following Playground's command schedule (commands redrawn
# within the episode) under the foot-space CPG with the command prior (docs/foot_space.md): at
# action 0 the trot's steps follow the live command open loop; the action corrects each leg's
# half step (+-4 cm per component) and frequency (+-1 Hz). Feet without a stance push
# (ground_penetration 0: the open-loop suite's yaw error 0.40 rad/s against 0.48 with 1 cm).
# PPO as configs/go1_cpg.yaml and go1_raw.yaml (16 envs x 256 steps, native vector env), with
# the initial action noise from three rounds of tuning trials (seed 100, scored on the command
# suite; benchmarks/results/tuning.jsonl, docs/go1.md): log_std -1, the best of five trials at
# 1M, where the arm's targets are (planar error 0.167 m/s against 0.210 for log_std -2, the
# config until then, whose results are variant prior_cpg_short_logstd_m2).
env_id: cpg_env/Go1Foot-v0
env_kwargs:
  gait: trot
  command_prior: true
  ground_penetration: 0.0
  command_schedule: playground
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
