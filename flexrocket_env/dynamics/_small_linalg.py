"""Allocation-free dense solvers for the tiny systems of the 3-D kernel.

:func:`.kernel3d.rhs3d` solves, per call, the mu x mu modal mass system E1 (Eqs. 48, 50-51),
the 6x6 base system (Eq. 53 or A5) and the 2x2 gimbal inertia mu_g (Eqs. A2-A6).  LAPACK
through ``np.linalg`` costs about a microsecond of call overhead and a few allocations per
system, more than the arithmetic; these loops work in place on caller-owned arrays.

Failure behaviour: no exception and no loop depends on the data.  A NaN or inf entry
propagates into the solution; an exactly zero pivot (a singular matrix) gives inf or NaN
(``x / 0``: inf for x != 0, NaN for x = 0 or NaN) instead of ``ZeroDivisionError``.  Callers
detect a failed step by checking the result for finiteness.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit

__all__ = ["safe_div", "solve_aug", "inv2"]


@njit
def safe_div(a: float, b: float) -> float:
    """``a / b`` with IEEE semantics for ``b == 0`` (inf or NaN, never an exception)."""
    if b != 0.0:
        return a / b
    if a != 0.0:  # NaN too: NaN * inf is NaN
        return a * math.copysign(math.inf, b)
    return math.nan


@njit
def solve_aug(Ab: np.ndarray, n: int) -> None:
    """Solve ``A X = B`` in place, ``Ab = [A | B]`` of shape (n, n + m).

    Gaussian elimination with partial (row) pivoting, as LAPACK ``gesv``; on return
    ``Ab[:, n:]`` holds X and ``Ab[:, :n]`` the upper factor (the multipliers are not kept).
    """
    ncol = Ab.shape[1]
    for k in range(n):
        piv = k
        amax = abs(Ab[k, k])
        for i in range(k + 1, n):
            v = abs(Ab[i, k])
            if v > amax:
                amax = v
                piv = i
        if piv != k:
            for j in range(k, ncol):
                tmp = Ab[k, j]
                Ab[k, j] = Ab[piv, j]
                Ab[piv, j] = tmp
        d = Ab[k, k]
        for i in range(k + 1, n):
            f = safe_div(Ab[i, k], d)
            for j in range(k + 1, ncol):
                Ab[i, j] -= f * Ab[k, j]
    for k in range(n - 1, -1, -1):
        d = Ab[k, k]
        for j in range(n, ncol):
            s = Ab[k, j]
            for c in range(k + 1, n):
                s -= Ab[k, c] * Ab[c, j]
            Ab[k, j] = safe_div(s, d)


@njit
def inv2(a00: float, a01: float, a10: float, a11: float) -> tuple[float, float, float, float]:
    """Inverse of the 2x2 matrix ``[[a00, a01], [a10, a11]]`` (adjugate / determinant)."""
    det = a00 * a11 - a01 * a10
    return safe_div(a11, det), safe_div(-a01, det), safe_div(-a10, det), safe_div(a00, det)
