"""Numerical building blocks with no vehicle in them: Lyapunov and Riccati solves of
batches, first-order-hold trajectories, level crossings, Van Loan's integrals.

This is the package's public face: other packages and the service import from here
(the import-linter contracts in pyproject.toml check it).
"""

from __future__ import annotations

from core.numerics.batch_lqr import (
    BatchLQR,
    lqr_batch,
)
from core.numerics.crossings import (
    first_crossing,
    last_exit,
)
from core.numerics.foh import (
    discretize_foh,
    foh_trajectories,
)
from core.numerics.lyapunov import (
    lyapunov_batch,
    quadratic_cost_from_state,
    solve_lyapunov,
)
from core.numerics.root_locus_lqr import (
    MAX_COND,
    MAX_ORDER,
    PlantPolynomials,
    lqr_root_locus,
    plant_polynomials,
)
from core.numerics.small_lyapunov import (
    lyapunov_into,
    lyapunov_small,
)
from core.numerics.stability import (
    STABILITY_MARGIN,
    is_stable,
)
from core.numerics.statistics import (
    rms,
)
from core.numerics.van_loan import (
    sampled_gramian,
)

__all__ = [
    "MAX_COND",
    "MAX_ORDER",
    "STABILITY_MARGIN",
    "BatchLQR",
    "PlantPolynomials",
    "discretize_foh",
    "first_crossing",
    "foh_trajectories",
    "is_stable",
    "last_exit",
    "lqr_batch",
    "lqr_root_locus",
    "lyapunov_batch",
    "lyapunov_into",
    "lyapunov_small",
    "plant_polynomials",
    "quadratic_cost_from_state",
    "rms",
    "sampled_gramian",
    "solve_lyapunov",
]
