# RL Baselines3 Zoo hyperparameters for a cpg_env robot (tried with rl_zoo3 2.9.2, SB3 2.9.2,
# gymnasium 1.4.0, torch 2.13.0+cpu; docs/training.md's "Working beside other tools" has the install):
#
#   python -m rl_zoo3.train --algo ppo --env cpg_env/Swimmer-v0 --gym-packages cpg_env \
#       --conf-file examples/rl_zoo_ppo.yml -f logs
#   MUJOCO_GL=egl python -c "import cpg_env, runpy; runpy.run_module('rl_zoo3.record_video', \
#       run_name='__main__')" --algo ppo --env cpg_env/Swimmer-v0 -f logs --exp-id 1 -n 200
#
# record_video has no --gym-packages, hence the import first; MUJOCO_GL=egl renders without a
# display. The values are those of configs/swimmer_cpg.yaml with the CPG's default settings
# (RL Zoo does not pass a config's env_kwargs on to record_video).
cpg_env/Swimmer-v0:
  normalize: true
  n_envs: 4
  n_timesteps: !!float 200000
  policy: 'MlpPolicy'
  n_steps: 1024
  batch_size: 256
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 20
  learning_rate: !!float 6e-4
  policy_kwargs: "dict(log_std_init=-0.5)"
