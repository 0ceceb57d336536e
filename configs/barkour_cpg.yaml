# Google Barkour vb (MuJoCo Menagerie) following a velocity command under the joint-space
# CPG: 12 channels on Menagerie's servos (kp 50), trot phase pattern, offsets starting at home
# (cpg_env/robots/barkour.py), on Playground's command schedule. The Go1 joint-space arm's PPO
# (configs/go1_cpg.yaml), untuned. The foot-space arm is configs/barkourfoot_cpg.yaml.
env_id: cpg_env/Barkour-v0
env_kwargs:
  gait: trot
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
