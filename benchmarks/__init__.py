"""Benchmarks of cpg-env, run from the repository root: ``python -m benchmarks.learning``
(the learning study: ``studies`` its definitions and results files, ``report`` and ``stats``
the report, ``maintenance`` its result commands) and the timing and robustness scripts
(``python benchmarks/env_step.py`` ..., or ``python -m benchmarks.env_step``)."""
