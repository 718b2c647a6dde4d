"""Suspension Studio numerical engine.

Pure numerics: no web, no files, no global state. Everything the dashboard
and the API show is computed here.

The engine is layered; a package imports only from the packages below it
(checked by the import-linter contracts in pyproject.toml, ``make lint``):

====================  ==========================================================
``engine``, ``warmup``  the entry points the service calls
``studies``, ``exports``  studies of a design; a design as files
``optimisation``      the generation loop, GA-LQR, NSGA-II, the Pareto design
``output_feedback``   Kalman filter, LQG, discrete controllers, margins
``design``            controller kinds and specs, FSFB, LQR, spec check, verdict
``simulation``        the evaluation kernel, metrics, comfort, scenarios
``models``            parameters, vehicles, state-space model, roads, sensors, loop
``numerics``          Lyapunov/Riccati batches, FOH trajectories, crossings
``base``              errors, memo caches, numba's decorators
====================  ==========================================================

Each package's ``__init__`` is its public face.
"""

__version__ = "0.1.0"
