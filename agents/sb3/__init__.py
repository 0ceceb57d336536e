"""The Stable-Baselines3 backend (``backend: sb3``, the default): ``algorithms`` (what
``algo:`` picks and what each config section holds), ``envs`` (vectorised and evaluation envs,
VecNormalize), ``batched`` (SB3's VecEnv over a native vector env), ``model`` (the algorithm
of a config), ``checkpoint`` (an agent as a snapshot of plain data), ``rollout_state`` (the
rest of an exact resume), ``agent`` (a trained agent loaded back), ``training`` (one run,
fresh or resumed, that survives kills) and its ``callbacks``.
"""
