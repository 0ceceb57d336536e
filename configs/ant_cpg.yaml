# Ant-v5 under CPG control (position mode, trot phase pattern), PPO with SB3's defaults.
# PD servos stiffer than the robot's defaults (kp 60, kd 5): at kp 60 a 0.6 rad target error
# asks for 36 N m, a quarter of the motors' 150, and the policies pinned amplitudes and offsets
# at their limits and levelled off near 2200 by 1M steps. Of five tuning trials (200k steps,
# seed 100; benchmarks/results/tuning.jsonl) kp 150, kd 10 did best (2323 against 1916).
env_id: cpg_env/Ant-v0
env_kwargs:
  gait: trot
  kp: 150.0
  kd: 10.0
n_envs: 1
normalize: true
total_timesteps: 1000000
ppo: {}
