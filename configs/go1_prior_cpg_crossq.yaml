# configs/go1_prior_cpg.yaml's robot and task (the foot-space CPG with the command prior, on
# Playground's command schedule) trained with CrossQ at the Ant's CrossQ settings
# (configs/ant_cpg_crossq.yaml: the paper's learning rate 1e-3, Adam beta1 0.5, policy delay 3,
# 256x2 networks, one gradient step per env step, 5000 random warm-up steps) and the task's
# discount (gamma 0.97, as its PPO). One env in the native vector env. Untuned.
env_id: cpg_env/Go1Foot-v0
env_kwargs:
  gait: trot
  command_prior: true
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
