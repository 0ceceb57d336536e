# Unitree Go1 under CPG control (trot), trained by RLlib's PPO (new API stack, Torch): the PPO
# settings of configs/go1_cpg.yaml under their RLlib names (2 env runners x 8 envs, 4096 steps
# per iteration, minibatches of 1024, 5 epochs), observations normalised by RLlib's
# MeanStdFilter. The RLlib backend is generic over env ids; this config has not been run here
# (Ray lives in its own virtual environment, docs/cluster.md).
backend: rllib
env_id: cpg_env/Go1-v0
env_kwargs:
  gait: trot
normalize: true
total_timesteps: 1000000
eval: {freq: 50000, episodes: 5}
checkpoint_freq: 200000
rllib:
  num_env_runners: 2
  num_envs_per_env_runner: 8
  train_batch_size_per_learner: 4096
  minibatch_size: 1024
  num_epochs: 5
  lr: 3.0e-4
  gamma: 0.97
  lambda_: 0.95
  clip_param: 0.2
  vf_clip_param: 10000.0
  entropy_coeff: 0.0
  use_kl_loss: false
  grad_clip: 1.0
  grad_clip_by: global_norm
  model_config:
    fcnet_hiddens: [256, 128]
    fcnet_activation: tanh
    vf_share_layers: false
