# One foot-space policy for the Go1, Spot and Barkour (cpg_env/QuadrupedsFoot-v0,
# cpg_env/many_quadrupeds.py, after ManyQuadrupeds): one robot per episode, drawn uniformly, the
# robot's size (legs' length, body height) at the end of the observation; each robot's layer
# scales the shared action to its own step length and body height. The single robots' arms'
# settings (configs/spotfoot_cpg.yaml: learned step directions, trot, Playground's command
# schedule) and PPO, untuned: 4 envs x 1024 steps per rollout, in SB3's DummyVecEnv (there is
# no native vector env of several robots).
env_id: cpg_env/QuadrupedsFoot-v0
env_kwargs:
  gait: trot
  step_direction: {low: -1.5708, high: 1.5708}
  command_schedule: playground
n_envs: 4
normalize: true
total_timesteps: 1000000
eval: {freq: 50000, episodes: 6}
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
