# Ant-v5 under CPG control (position mode, trot phase pattern), trained by RLlib's PPO (new API
# stack, Torch): SB3's PPO defaults of configs/ant_cpg.yaml under their RLlib names (2 env
# runners x 2 envs x 1024 steps per iteration, minibatches of 128 so that an iteration makes as
# many updates per sample as SB3's 2048 / 64), observations normalised by RLlib's MeanStdFilter.
backend: rllib
env_id: cpg_env/Ant-v0
env_kwargs:
  gait: trot
normalize: true
total_timesteps: 1000000
eval: {freq: 50000, episodes: 5}
checkpoint_freq: 200000
rllib:
  num_env_runners: 2
  num_envs_per_env_runner: 2
  train_batch_size_per_learner: 4096
  minibatch_size: 128
  num_epochs: 10
  lr: 3.0e-4
  gamma: 0.99
  lambda_: 0.95
  clip_param: 0.2
  vf_clip_param: 10000.0
  entropy_coeff: 0.0
  use_kl_loss: false
  grad_clip: 0.5
  grad_clip_by: global_norm
  model_config:
    fcnet_hiddens: [64, 64]
    fcnet_activation: tanh
    vf_share_layers: false
