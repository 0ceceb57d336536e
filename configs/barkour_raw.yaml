# Google Barkour vb (MuJoCo Menagerie) following a velocity command, the joint-target twin:
# servo targets home + 0.3 rad x action (Playground's Barkour action scale) on Menagerie's servos,
# on Playground's command schedule. The Go1 twin's PPO (configs/go1_raw.yaml), untuned: 16 envs
# x 256 steps = 4096 per rollout, as the CPG arm's, minibatches of 1024, 5 epochs, gamma 0.97,
# in the native vector env.
env_id: cpg_env/BarkourRaw-v0
env_kwargs:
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
