"""The RLlib backend (``backend: rllib``): the same configs trained by RLlib's PPO (new API
stack, Torch) on a local Ray instance or on a cluster, into a run directory laid out like a
Stable-Baselines3 run. ``schema``: the ``rllib`` section and RLlib's PPOConfig of a config;
``cluster``: Ray itself and the workers' env; ``checkpoints``; ``agent``: a trained policy
loaded back; ``training``: the training loop. Ray is imported inside the functions that need
it, so that these modules (and a config that does not use them) load where Ray is not
installed.
"""
