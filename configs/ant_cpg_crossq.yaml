# Ant-v5 under CPG control (the ant_cpg arm's env: trot, kp 150, kd 10) trained with CrossQ
# (Bhatt et al. 2024, sb3-contrib): batch-renormalised critics without target networks, the
# paper's learning rate 1e-3 with Adam's beta1 0.5, policy delay 3, one gradient step per env
# step. Networks 256x2 for actor and critics (the paper's critics are 2048 wide; on one CPU
# core that costs several times more per update: benchmarks/update_cost.py). No observation
# normalisation: the critics' batch renormalisation does that job. Warm-up 5000 random steps.
env_id: cpg_env/Ant-v0
env_kwargs:
  gait: trot
  kp: 150.0
  kd: 10.0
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
