"""cpg-env: Central Pattern Generators as action spaces for MuJoCo robots."""

from cpg_env.cpg import CPG

__all__ = ["CPG"]
