# Swimmer-v5 under CPG control, trained by RLlib's PPO (new API stack, Torch) on a local Ray
# instance or a cluster (train.py --ray-address). The env as configs/swimmer_cpg.yaml; PPO's
# settings follow that config under their RLlib names, with observations normalised by RLlib's
# MeanStdFilter (RLlib does not normalise rewards, so the value loss is not clipped).
backend: rllib
env_id: cpg_env/Swimmer-v0
env_kwargs:
  offset: 0.0
normalize: true
total_timesteps: 300000
eval: {freq: 20000, episodes: 5}
checkpoint_freq: 100000
rllib:
  num_env_runners: 2
  num_envs_per_env_runner: 2
  train_batch_size_per_learner: 4096
  minibatch_size: 256
  num_epochs: 20
  lr: 6.0e-4
  gamma: 0.995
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
