"""The Stable-Baselines3 backend (``backend: sb3``, the default): ``envs`` (vectorised and
evaluation envs, VecNormalize), ``batched`` (SB3's VecEnv over a native vector env), ``model``
(PPO of a config), ``checkpoint`` (a PPO agent as a snapshot of plain data), ``agent`` (a
trained agent loaded back), ``training`` (one run, fresh or resumed, that survives kills).
"""
