# Google Barkour vb (MuJoCo Menagerie) following a velocity command under the foot-space CPG
# of CPG-RL (docs/foot_space.md): 4 oscillators, amplitude, frequency and step direction per
# leg (lateral steps and turning, within +-90 degrees of forward), trot, Barkour's body height and
# step length (cpg_env/robots/barkour.py), on Playground's command schedule (commands redrawn
# within the episode). The Go1 foot-space arm's PPO (configs/go1foot_cpg.yaml), untuned: 4 envs
# x 1024 steps per rollout, minibatches of 1024, 5 epochs, gamma 0.97, in the native vector env.
env_id: cpg_env/BarkourFoot-v0
env_kwargs:
  gait: trot
  step_direction: {low: -1.5708, high: 1.5708}
  command_schedule: playground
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
