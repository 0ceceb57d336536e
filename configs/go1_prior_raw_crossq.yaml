# The joint-target twin of configs/go1_prior_cpg_crossq.yaml (configs/go1_prior_raw.yaml's
# env: joint-target residuals of 0.5 rad per unit action around the prior's trot) with the
# same CrossQ settings. Untuned.
env_id: cpg_env/Go1Foot-v0
env_kwargs:
  gait: trot
  command_prior: true
  joint_residual: 0.5
  ground_penetration: 0.0
  command_schedule: playground
algo: crossq
n_envs: 1
vec_env: batched
normalize: false
total_timesteps: 200000
eval: {freq: 25000, episodes: 5}
checkpoint_freq: 50000
crossq:
  learning_starts: 5000
  gamma: 0.97
  policy_kwargs:
    net_arch: {pi: [256, 256], qf: [256, 256]}
    optimizer_kwargs: {betas: [0.5, 0.999]}
