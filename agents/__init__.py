"""Thin helpers on top of Stable-Baselines3: configs, building agents, training, evaluation and
the open-loop baseline."""
