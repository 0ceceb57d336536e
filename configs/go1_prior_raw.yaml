# The joint-target twin of configs/go1_prior_cpg.yaml: the same robot, command schedule,
# observation and prior, whose open-loop trot (the prior's foot targets through the same IK) the
# action changes by joint-target residuals, 0.5 rad per unit action (Playground's action
# scale, as the plain twin's), instead of by the CPG's inputs. It separates what the prior
# gives from what the CPG's action space gives. The same PPO settings, tuned under the same
# trials as the CPG arm's (seed 100, the command suite; docs/go1.md): log_std -2 (best of three
# at 200k in the first round) and 10 epochs per rollout (best of four at 200k and at 1M in the
# third: planar error 0.107 m/s at 1M against 0.131 for 5 epochs, whose results are variant
# prior_raw_short_epochs5).
env_id: cpg_env/Go1Foot-v0
env_kwargs:
  gait: trot
  command_prior: true
  joint_residual: 0.5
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
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.97
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs:
    log_std_init: -2
    net_arch: {pi: [256, 128], vf: [256, 128]}
