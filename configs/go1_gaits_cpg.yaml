# The Go1's foot-space CPG around the command prior (configs/go1_prior_cpg.yaml) with the gait
# as part of the command (docs/gaits.md): each episode starts in trot, walk or bound (drawn
# uniformly), redrawn within the episode at exponentially distributed intervals of mean 5 s, as
# Playground's schedule redraws the velocity command. The observation ends with the gait's
# one-hot; on a change the CPG's target phase shifts move to the new pattern and the coupling
# carries the legs there. Pace is left out: the prior's pace falls open loop at 3 Hz (3 of 6
# fixed commands), the other three do not. The same PPO settings, untuned.
env_id: cpg_env/Go1Foot-v0
env_kwargs:
  gait: trot
  gaits: [trot, walk, bound]
  gait_interval: 5.0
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
