"""Kept for older imports: the SB3 builders now live in agents.sb3 (envs, model, agent) and
loading a run of either backend in agents.backends. New code imports those."""

from __future__ import annotations

from agents.backends import load_agent
from agents.sb3.agent import Agent
from agents.sb3.batched import BatchedVecEnv
from agents.sb3.envs import SpacesEnv, gym_id, make_eval_env, make_training_env
from agents.sb3.model import make_model

__all__ = [
    "Agent",
    "BatchedVecEnv",
    "SpacesEnv",
    "gym_id",
    "load_agent",
    "make_eval_env",
    "make_model",
    "make_training_env",
]
