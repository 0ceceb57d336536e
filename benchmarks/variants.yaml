# Tuning trials and ablations of the learning benchmark (benchmarks/learning.py).
#
# A variant is one of the shipped configs, configs/<robot>_<arm>.yaml with arm cpg or raw,
# with train.py-style overrides (`set`: KEY=VALUE sets a key, ~KEY removes one, which gives it
# back its default). Results of variant V go to
# benchmarks/results/<robot>_<V>_s<seed>.jsonl, or under results/tuning/ for --tune trials.
# The tuning protocol (docs/benchmarks.md): every arm of a robot gets the same number of
# trials at the same budget (200k steps, seed 100, fresh 10-episode evaluation); the best
# trial becomes the arm's config.

swimmer:
  raw_base: {arm: raw}
  raw_logstd_m05: {arm: raw, set: [ppo.policy_kwargs.log_std_init=-0.5]}
  raw_gamma0995: {arm: raw, set: [ppo.gamma=0.995, ppo.gae_lambda=0.95]}
  raw_epochs20: {arm: raw, set: [ppo.n_epochs=20]}
  raw_lr1e3: {arm: raw, set: [ppo.learning_rate=1.0e-3]}
  raw_8x512: {arm: raw, set: [n_envs=8, ppo.n_steps=512]}
  raw_logstd_m05_epochs20: {arm: raw, set: [ppo.policy_kwargs.log_std_init=-0.5, ppo.n_epochs=20]}
  # After the 1M runs: the CPG policies hold the first joint's amplitude at the top of its range
  # (1.5 rad) in 88 % of steps, and raw seed 0 passed them at 1M (358.4 against 351.9). Amplitudes
  # up to the joints' range (100 degrees, 1.75 rad); the raw arm's partner trial, a wider network.
  cpg_amplitude175: {arm: cpg, set: ["env_kwargs.amplitude={low: 0.0, high: 1.75}"]}
  # The CPG arm's config until that trial, the robot's default amplitude range (up to 1.5 rad):
  # its benchmark results (seeds 0-4 to 200k, 0-2 to 500k, 0-1 to 1M) are kept under this name.
  cpg_amplitude15: {arm: cpg, set: ["env_kwargs.amplitude={low: 0.0, high: 1.5}"]}
  raw_net256: {arm: raw, set: ["ppo.policy_kwargs.net_arch=[256, 256]"]}

halfcheetah:
  # The CPG arm's config was torque mode until the 1M runs; its results are kept as cpg_torque.
  # The CPG trials and ablations that ran on it state it: ~KEY removes position mode's keys
  # (mode, kp, kd), which gives back torque mode, so that they resolve to what ran.
  cpg_torque: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd]}
  # Ablations of the CPG arm (run on the benchmark seeds, results under their own names):
  # which part of the CPG layer costs HalfCheetah its return.
  cpg_per_channel_freq: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, env_kwargs.per_channel_frequency=true]}
  cpg_uncoupled: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, "env_kwargs.coupling=[]", env_kwargs.per_channel_frequency=true]}
  cpg_default_rates: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, env_kwargs.mu=2.0, env_kwargs.a=10.0]}
  cpg_fast_rates: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, env_kwargs.mu=10.0, env_kwargs.a=40.0]}
  cpg_fast_offsets: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, env_kwargs.b=80.0]}
  # The CPG arm's config until the frequency trials: gait frequency 1 to 4 Hz. Its benchmark
  # results (seeds 0-2 to 200k, seed 0 to 1M) are kept under this name.
  cpg_freq4: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, "env_kwargs.frequency={low: 1.0, high: 4.0}"]}
  # Two ablations run on the 1-4 Hz config (seed 0), kept under these names.
  cpg_freq4_per_channel_freq:
    arm: cpg
    set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, "env_kwargs.frequency={low: 1.0, high: 4.0}", env_kwargs.per_channel_frequency=true]
  cpg_freq4_fast_offsets: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, "env_kwargs.frequency={low: 1.0, high: 4.0}", env_kwargs.b=80.0]}
  # A gait frequency range up to 8 Hz (then 1 to 4 Hz; since the frequency trials, the config).
  cpg_freq_high: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, "env_kwargs.frequency={low: 1.0, high: 8.0}"]}
  # And amplitudes up to twice the half control range: the actuator clips the sine into a
  # near-square wave, the bang-bang shape the raw policies learn.
  cpg_freq_high_amp2:
    arm: cpg
    set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, "env_kwargs.frequency={low: 1.0, high: 8.0}", "env_kwargs.amplitude={low: 0.0, high: 2.0}"]
  # The same change to both arms' configs (their PPO settings are the same): a smaller initial
  # action noise. log_std -1 puts a standard deviation of 0.37 on every action in [-1, 1], on
  # the CPG's frequency (1 to 8 Hz) a jitter of about 1.3 Hz at every env step.
  cpg_logstd_m2: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, ppo.policy_kwargs.log_std_init=-2]}
  # (The raw trials from here to raw_logstd_decay ran against the raw config of their day,
  # RL Zoo's set with lr 1e-4 and log_std -1, and state it, so that they resolve to what ran.)
  raw_logstd_m2: {arm: raw, set: [ppo.learning_rate=1.0e-4, ppo.policy_kwargs.log_std_init=-2]}
  # Temporally correlated exploration for both arms alike (gSDE, Raffin et al. 2022): the noise
  # is a function of the policy's last hidden layer, redrawn every 4 env steps, at RL Zoo's
  # gSDE initial scale (log_std -2 on the exploration matrix).
  cpg_gsde: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, ppo.use_sde=true, ppo.sde_sample_freq=4, ppo.policy_kwargs.log_std_init=-2]}
  raw_gsde: {arm: raw, set: [ppo.learning_rate=1.0e-4, ppo.use_sde=true, ppo.sde_sample_freq=4, ppo.policy_kwargs.log_std_init=-2]}
  # The two ablations that cut the falls, together, with servos half as stiff as the config's
  # (0.8x the joint stiffness) so that they saturate less; and the raw arm's partner trial.
  cpg_position_soft_logstd_m2:
    arm: cpg
    set:
      - env_kwargs.mode=position
      - "env_kwargs.kp=[192, 144, 96, 144, 96, 48]"
      - "env_kwargs.kd=[19.2, 14.4, 9.6, 14.4, 9.6, 4.8]"
      - ppo.policy_kwargs.log_std_init=-2
  raw_n1024: {arm: raw, set: [ppo.learning_rate=1.0e-4, ppo.policy_kwargs.log_std_init=-1, ppo.n_steps=1024]}
  # The noise on a schedule instead of learned, both arms alike (log_std_schedule): from the
  # configs' -1 down to -2.5 (standard deviation 0.08, the raw arm's learned value at 500k) by
  # 200k steps, then held.
  cpg_logstd_decay: {arm: cpg, set: [~env_kwargs.mode, ~env_kwargs.kp, ~env_kwargs.kd, "log_std_schedule={start: -1.0, end: -2.5, steps: 200000}"]}
  raw_logstd_decay:
    arm: raw
    set:
      - ppo.learning_rate=1.0e-4
      - ppo.policy_kwargs.log_std_init=-1
      - "log_std_schedule={start: -1.0, end: -2.5, steps: 200000}"
  # The first tuning trials of the raw arm, against RL Zoo's HalfCheetah PPO (then and now the
  # raw config; raw_base and raw_rlzoo are it). raw_lr1e4_logstd_m1 won them at 200k and was
  # the raw config until the 1M runs, where it reached 3110 against RL Zoo's 5843 (mean of 3
  # seeds); its benchmark results are kept under its name.
  raw_base: {arm: raw}
  raw_rlzoo: {arm: raw, set: [ppo.learning_rate=2.0633e-5, ppo.policy_kwargs.log_std_init=-2]}
  raw_lr1e4_logstd_m1: {arm: raw, set: [ppo.learning_rate=1.0e-4, ppo.policy_kwargs.log_std_init=-1]}
  raw_lr3e4_2048: {arm: raw, set: [ppo.learning_rate=3.0e-4, ppo.policy_kwargs.log_std_init=-1, ppo.n_steps=2048, ppo.n_epochs=10, ppo.gamma=0.99, ppo.gae_lambda=0.95]}
  raw_lr5e5: {arm: raw, set: [ppo.learning_rate=5.0e-5]}
  raw_logstd_m1: {arm: raw, set: [ppo.policy_kwargs.log_std_init=-1]}

ant:
  # The first six trials ran against the configs of their day, and state them: ant_raw.yaml
  # was RL Zoo's Ant PPO (SB3's defaults, normalised), ant_cpg.yaml SB3's defaults with the
  # robot's default servos. Those configs left the keys below unstated, so the trials remove
  # them (~KEY gives a key back its default) and resolve to the hashes logged in tuning.jsonl;
  # cpg_logstd_m1_lr1e4 alone ran before config_sha hashed only the learning keys, and its logged
  # hash is of that definition. raw_logstd_m1_lr1e4 won; after the next four, raw_logstd_m2 and
  # cpg_stiff are ant_raw.yaml and ant_cpg.yaml.
  raw_base: {arm: raw, set: [~ppo.learning_rate, ~ppo.policy_kwargs]}
  # RL Zoo's Ant PPO written out (SB3's defaults), the raw arm's config until those trials:
  # its benchmark results (seeds 0-2, up to 1M) are kept under this name.
  raw_rlzoo: {arm: raw, set: [ppo.learning_rate=3.0e-4, ppo.policy_kwargs.log_std_init=0.0]}
  raw_logstd_m1: {arm: raw, set: [~ppo.learning_rate, ppo.policy_kwargs.log_std_init=-1]}
  # log_std -1 with lr 1e-4 was the raw arm's config after those trials: its benchmark results
  # (seeds 0-4 to 200k, 0-2 to 1M) are kept under this name.
  raw_logstd_m1_lr1e4: {arm: raw, set: [ppo.policy_kwargs.log_std_init=-1, ppo.learning_rate=1.0e-4]}
  cpg_base: {arm: cpg, set: [~env_kwargs.kp, ~env_kwargs.kd]}
  cpg_logstd_m1: {arm: cpg, set: [~env_kwargs.kp, ~env_kwargs.kd, ppo.policy_kwargs.log_std_init=-1]}
  cpg_logstd_m1_lr1e4:
    arm: cpg
    set: [~env_kwargs.kp, ~env_kwargs.kd, ppo.policy_kwargs.log_std_init=-1, ppo.learning_rate=1.0e-4]
  # Trials after the 1M plateau (CPG 2199 against raw 2872). The CPG arm's PD servos (kp 60 N m
  # per rad) put at most 36 N m (a quarter of the motors' 150) behind a 0.6 rad target error, and
  # its final policies pin the amplitudes and offsets at their limits: stiffer servos.
  cpg_stiff: {arm: cpg, set: [env_kwargs.kp=150.0, env_kwargs.kd=10.0]}
  # The CPG arm's config until then, the robot's default servos: its benchmark results (seeds
  # 0-4 to 200k, 0-2 to 1M) are kept under this name.
  cpg_kp60: {arm: cpg, set: [env_kwargs.kp=60.0, env_kwargs.kd=5.0]}
  # Temporally correlated exploration (gSDE), both arms alike, as on HalfCheetah.
  cpg_gsde:
    arm: cpg
    set: [~env_kwargs.kp, ~env_kwargs.kd, ppo.use_sde=true, ppo.sde_sample_freq=4, ppo.policy_kwargs.log_std_init=-2]
  raw_gsde: {arm: raw, set: [ppo.learning_rate=1.0e-4, ppo.use_sde=true, ppo.sde_sample_freq=4, ppo.policy_kwargs.log_std_init=-2]}
  # The raw arm's partner trial of cpg_stiff: a smaller initial noise.
  raw_logstd_m2: {arm: raw, set: [ppo.policy_kwargs.log_std_init=-2]}
  # Other algorithms (train.py's algo: key), each arm's config in configs/ant_<arm>_<algo>.yaml:
  # CrossQ and SAC on both arms, TD3 and TQC on the CPG arm, at their published settings.
  cpg_crossq: {arm: cpg, config: ant_cpg_crossq}
  raw_crossq: {arm: raw, config: ant_raw_crossq}
  cpg_sac: {arm: cpg, config: ant_cpg_sac}
  raw_sac: {arm: raw, config: ant_raw_sac}
  cpg_td3: {arm: cpg, config: ant_cpg_td3}
  cpg_tqc: {arm: cpg, config: ant_cpg_tqc}

go1:
  # First trials, one per arm, 200k on seed 100 against the configs as first written. The CPG
  # arm fell in 90 % of episodes at 50k on seed 0 (40 % at 200k): at action 0 its ranges' middle
  # is a trot of its own (hips swinging 0.1 rad, 1.75 Hz, offsets at home), not the open-loop
  # trot that walks. cpg_nominal centres every range on that open-loop trot (the registry's
  # preset): amplitudes 0 to twice the preset's, frequency 2.7 +- 1 Hz, offsets the preset's
  # +- 0.2 rad (hips) and +- 0.3 rad (thighs, calves).
  cpg_base: {arm: cpg}
  raw_base: {arm: raw}
  cpg_nominal:
    arm: cpg
    set:
      - "env_kwargs.amplitude={low: 0.0, high: [0.05, 0.6, 0.75, 0.05, 0.6, 0.75, 0.05, 0.6, 0.75, 0.05, 0.6, 0.75]}"
      - "env_kwargs.frequency={low: 1.7, high: 3.7}"
      - "env_kwargs.offset={low: [-0.2, 0.316, -2.175, -0.2, 0.316, -2.175, -0.2, 0.928, -2.466, -0.2, 0.928, -2.466], high: [0.2, 0.916, -1.575, 0.2, 0.916, -1.575, 0.2, 1.528, -1.866, 0.2, 1.528, -1.866]}"
  # The raw arm stood still at home from 50k on (no falls, planar error 0.76 m/s, the size of
  # the commands). Its partner trial: Playground's PPO entropy cost, 0.01, to keep exploring.
  raw_ent001: {arm: raw, set: [ppo.ent_coef=0.01]}
  # The foot-space arm: the CPG arm's PPO and budget on
  # cpg_env/Go1Foot-v0 (CPG-RL's oscillators and inverse kinematics, trot) with the joint-space
  # arm's PPO settings (16 envs of 256 steps), in its native vector env; runs before 2026-12-18
  # stepped them in a DummyVecEnv (the same physics; vec_env does not enter the config's hash).
  cpg_foot: {arm: cpg, set: [env_id=cpg_env/Go1Foot-v0, vec_env=batched]}
  # The foot-space arm with learned step directions per leg (lateral steps and turning, within
  # +-90 degrees of forward; docs/foot_space.md), all else as cpg_foot.
  cpg_foot_steer: {arm: cpg, set: [env_id=cpg_env/Go1Foot-v0, vec_env=batched, "env_kwargs.step_direction={low: -1.5708, high: 1.5708}"]}
  # Command following (docs/go1.md): all four on Playground's command schedule (commands redrawn
  # within the episode), evaluated on the command suite (agents.commands: standing, 8 directions
  # at 0.4 and 0.8 m/s, turns on the spot, 10 random draws; 10 s each).
  # cmd_raw: the joint-target twin around home; cmd_steer: the steering foot-space arm;
  # prior_raw: the twin around the command prior's trot; prior_cpg: the foot-space CPG around it.
  cmd_raw: {arm: raw, suite: true, set: [env_kwargs.command_schedule=playground]}
  cmd_steer:
    arm: cpg
    suite: true
    set: [env_id=cpg_env/Go1Foot-v0, vec_env=batched, "env_kwargs.step_direction={low: -1.5708, high: 1.5708}", env_kwargs.command_schedule=playground]
  prior_raw: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5]}
  prior_cpg: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-2]}
  # The two prior arms under CrossQ (configs/go1_prior_<arm>_crossq.yaml), untuned.
  prior_raw_crossq: {arm: raw, config: go1_prior_raw_crossq, suite: true}
  prior_cpg_crossq: {arm: cpg, config: go1_prior_cpg_crossq, suite: true}
  # Their first trial: the 5000 warm-up steps taken by the policy itself with gSDE's small
  # initial noise (log_std -3: about action 0, the prior's trot) instead of uniform random
  # actions, which left both arms worse than their open loop at 20k.
  prior_raw_crossq_sde: {arm: raw, config: go1_prior_raw_crossq, suite: true, set: [crossq.use_sde=true, crossq.use_sde_at_warmup=true]}
  prior_cpg_crossq_sde: {arm: cpg, config: go1_prior_cpg_crossq, suite: true, set: [crossq.use_sde=true, crossq.use_sde_at_warmup=true]}
  # Tuning trials of the two prior arms (seed 100, scored on the command suite at 200k and
  # 1M, the budget of the arm's targets): the config of the day (base, log_std -1) and the
  # same two changes for each, the initial action noise down (log_std -2) and twice the
  # authority of the action (the CPG arm's half-step corrections +-8 cm instead of 4, the
  # twin's residuals 1 rad per unit instead of 0.5). log_std -2 did best for both and was
  # their config until the third round (below); the trials state log_std -1 where it ran.
  prior_cpg_base: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-1]}
  prior_raw_base: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5, ppo.policy_kwargs.log_std_init=-1]}
  prior_cpg_logstd_m2: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-2]}
  prior_raw_logstd_m2: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5, ppo.policy_kwargs.log_std_init=-2]}
  prior_cpg_wide: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-1, "env_kwargs.command_prior={correction_step: 0.08}"]}
  prior_raw_wide: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5, ppo.policy_kwargs.log_std_init=-1, env_kwargs.joint_residual=1.0]}
  # A second round of the same trials for both prior arms, from their configs (log_std -2):
  # a faster learner (learning rate 1e-3 instead of 3e-4; twice the epochs per rollout),
  prior_cpg_lr1e3: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-2, ppo.learning_rate=0.001]}
  prior_raw_lr1e3: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5, ppo.learning_rate=0.001]}
  prior_cpg_epochs10: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-2, ppo.n_epochs=10]}
  prior_raw_epochs10: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=10]}
  # and half the authority of the action (corrections of +-2 cm; residuals 0.25 rad per unit)
  prior_cpg_narrow: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-2, "env_kwargs.command_prior={correction_step: 0.02}"]}
  prior_raw_narrow: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5, env_kwargs.joint_residual=0.25]}
  # The two prior arms' configs as they are (after the third tuning round below: the CPG arm's
  # log_std -1, the twin's 10 epochs), trained after the prior's step directions were made to
  # turn the short way (cpg_env.foot_trajectory.prior_inputs): every result of the prior arms
  # above and below, but for the third round, was trained before that fix.
  prior_cpg_short: {arm: cpg, config: go1_prior_cpg, suite: true}
  prior_raw_short: {arm: raw, config: go1_prior_raw, suite: true}
  # The same two arms after the fix with the configs before the third round (log_std -2, 5
  # epochs): seeds 1-3 to 3M.
  prior_cpg_short_logstd_m2: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-2]}
  prior_raw_short_epochs5: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5]}
  # A third round of tuning trials, the first after that fix (seed 100; scored at 200k and at
  # 1M, where the CPG arm's targets are): each config as it was (log_std -2, 5 epochs), and from it
  # the initial noise up again (log_std -1: the fix removed what made noise cost falls), a
  # faster learner (learning rate 1e-3; 10 epochs), twice the CPG arm's corrections (+-8 cm).
  prior_cpg_r3_base: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-2]}
  prior_raw_r3_base: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5]}
  prior_cpg_r3_logstd_m1: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-1]}
  prior_raw_r3_logstd_m1: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5, ppo.policy_kwargs.log_std_init=-1]}
  prior_cpg_r3_lr1e3: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-2, ppo.learning_rate=0.001]}
  prior_raw_r3_lr1e3: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5, ppo.learning_rate=0.001]}
  prior_cpg_r3_epochs10: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-2, ppo.n_epochs=10]}
  prior_raw_r3_epochs10: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=10]}
  prior_cpg_r3_wide: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-2, "env_kwargs.command_prior={correction_step: 0.08}"]}
  # The third round's best trials at 1M (the CPG arm's log_std -1, the twin's 10 epochs) ran on
  # the benchmark's seeds as prior_cpg_short_logstd_m1 and prior_raw_short_epochs10, and are
  # the configs now: their results are prior_cpg_short's and prior_raw_short's.
  # The two prior arms' configs until the first round of trials (log_std -1): their benchmark results
  # (seeds 1-3 to 3M) are kept under these names.
  prior_cpg_logstd_m1: {arm: cpg, config: go1_prior_cpg, suite: true, set: [ppo.policy_kwargs.log_std_init=-1]}
  prior_raw_logstd_m1: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5, ppo.policy_kwargs.log_std_init=-1]}
  # The gait as part of the command (docs/gaits.md): the foot-space CPG around the prior, its
  # gait (trot, walk or bound) drawn at reset and redrawn every 5 s on average; and the twin
  # around the prior in walk and in bound (with prior_raw's trot, the per-gait joint-target
  # policies that a gait switch can swap between; log_std -1, as the trot twin's run of
  # prior_raw_logstd_m1).
  gaits_cpg: {arm: cpg, config: go1_gaits_cpg, suite: true}
  prior_raw_walk: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5, ppo.policy_kwargs.log_std_init=-1, env_kwargs.gait=walk]}
  prior_raw_bound: {arm: raw, config: go1_prior_raw, suite: true, set: [ppo.n_epochs=5, ppo.policy_kwargs.log_std_init=-1, env_kwargs.gait=bound]}
  # The steering foot-space arm with its phase shifts learned too (gait=None): does a policy
  # change gait with speed by itself (docs/gaits.md)?
  cmd_steer_phases:
    arm: cpg
    suite: true
    set: [env_id=cpg_env/Go1Foot-v0, vec_env=batched, "env_kwargs.step_direction={low: -1.5708, high: 1.5708}", env_kwargs.command_schedule=playground, env_kwargs.gait=null]

hopper:
  # First trials, three per arm, 200k on seed 100 (the protocol), against the configs as first
  # written (RL Zoo's Hopper PPO on both arms, log_std -2): the config itself; more initial
  # action noise (log_std -1); and one change per arm. The CPG arm's: offsets that settle 8x
  # faster (b 80 per s instead of the amplitudes' a, 10), since balancing a hopper is feedback
  # through the offsets; the raw arm's: twice the learning rate. log_std -1 won on both arms
  # (CPG 208.5 against 162.7, raw 990.0 against 278.5) and is both configs now; the other
  # trials state the -2 they ran with.
  cpg_base: {arm: cpg, set: [ppo.policy_kwargs.log_std_init=-2]}
  raw_base: {arm: raw, set: [ppo.policy_kwargs.log_std_init=-2]}
  cpg_logstd_m1: {arm: cpg, set: [ppo.policy_kwargs.log_std_init=-1]}
  raw_logstd_m1: {arm: raw, set: [ppo.policy_kwargs.log_std_init=-1]}
  cpg_fast_offsets: {arm: cpg, set: [env_kwargs.b=80.0, ppo.policy_kwargs.log_std_init=-2]}
  raw_lr2x: {arm: raw, set: [ppo.learning_rate=1.961656e-4, ppo.policy_kwargs.log_std_init=-2]}

walker2d:
  # The Hopper's three trials per arm on Walker2d (RL Zoo's Walker2d PPO, which leaves
  # log_std at SB3's 0). The CPG arm's winner was the fast offsets (310.6 against 294.9 for
  # the config, 175.4 for log_std -1), the raw arm's log_std -1 (586.6 against 579.5 and
  # 504.2); both are the configs now, and the other trials remove them (~KEY) as they ran.
  cpg_base: {arm: cpg, set: [~env_kwargs.b]}
  raw_base: {arm: raw, set: [~ppo.policy_kwargs]}
  cpg_logstd_m1: {arm: cpg, set: [~env_kwargs.b, ppo.policy_kwargs.log_std_init=-1]}
  raw_logstd_m1: {arm: raw, set: [ppo.policy_kwargs.log_std_init=-1]}
  cpg_fast_offsets: {arm: cpg, set: [env_kwargs.b=80.0]}
  raw_lr2x: {arm: raw, set: [~ppo.policy_kwargs, ppo.learning_rate=1.010082e-4]}

spot:
  # Command following on Playground's command schedule, evaluated on the command suite
  # (agents.commands), as the Go1's arms: the foot-space CPG with learned step directions
  # (configs/spotfoot_cpg.yaml) and the joint-target twin around home (configs/spot_raw.yaml).
  cmd_steer: {arm: cpg, config: spotfoot_cpg, suite: true}
  cmd_raw: {arm: raw, suite: true}

barkour:
  # As Spot's: the foot-space CPG with learned step directions (configs/barkourfoot_cpg.yaml)
  # and the joint-target twin around home (configs/barkour_raw.yaml), on Playground's command
  # schedule, evaluated on the command suite.
  cmd_steer: {arm: cpg, config: barkourfoot_cpg, suite: true}
  cmd_raw: {arm: raw, suite: true}
