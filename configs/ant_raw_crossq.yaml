# Raw-action twin of Ant-v5 (the ant_raw arm's env) trained with CrossQ at the CPG arm's
# settings (configs/ant_cpg_crossq.yaml): CrossQ (Bhatt et al. 2024, sb3-contrib), the paper's
# learning rate 1e-3 with Adam's beta1 0.5, policy delay 3, one gradient step per env step,
# 256x2 networks, no observation normalisation, 5000 random warm-up steps.
env_id: cpg_env/AntRaw-v0
algo: crossq
n_envs: 1
normalize: false
total_timesteps: 200000
eval: {freq: 10000, episodes: 5}
crossq:
  learning_starts: 5000
  policy_kwargs:
    net_arch: {pi: [256, 256], qf: [256, 256]}
    optimizer_kwargs: {betas: [0.5, 0.999]}
