"""Numerical singularity detection and handling (paper, section 4, eqs. 12–13, Fig. 14).

The first step of PNS is the full singular value decomposition of the
``(n, m)`` Jacobian (``n = 6`` task rows, ``m = nq`` joints),

    J = U Σ Vᵀ,   U: (n, n),  Σ = diag(σ_1 ≥ … ≥ σ_p),  V: (m, m),  p = min(n, m).

**Detection (eq. 12).** ``σ_crit := ε · σ_max`` with ``σ_max = σ_1``; a singular
value ``σ_a`` is *critical* when ``σ_a < 2 σ_crit``.

**Handling (eq. 13).** Every critical value is propped up by the quadratic

    σ_a,mod := σ_a² / (4 σ_crit) + σ_crit,

which equals ``2σ_crit`` with slope 1 at ``σ_a = 2σ_crit`` (value and slope
continuous, so the joint acceleration stays continuous) and is ≥ ``σ_crit``
everywhere (its minimum, reached at ``σ_a = 0``). The handled pseudo-inverse
is ``J⁺_mod = V_p Σ_mod⁻¹ Uᵀ`` (``V_p`` the first ``p`` columns of V), so
``‖J⁺_mod ẋ‖ ≤ ‖ẋ‖ / σ_crit`` for every ẋ, exactly singular J included.

**Null space.** ``N := V[:, p:]`` (the last ``m − p`` columns of V), an
orthonormal basis of the null space of the *modified* Jacobian
``U Σ_mod V_pᵀ``, which has full row rank ``p`` by construction. At an exact
singularity the true null space of J is larger (the column of V_p whose σ
vanished is in it too), but PNS keeps that direction in the particular part,
where the handled σ_mod gives it a bounded velocity; the optimisation space
stays ``m − p`` dimensional and orthonormal, with no scaling problem or rank
loss (the paper's argument for PNS over FSP).

Passing *through* an exact singularity. Along a path on which σ_a goes to 0
and back (its analytic, signed continuation changes sign), the singular pair
``(u_a, v_a)`` changes relative sign at σ_a = 0 while ``σ_a,mod`` stays
``≥ σ_crit``; the term ``v_a u_aᵀ ẋ / σ_a,mod`` therefore jumps by
``2|u_aᵀẋ| / σ_crit`` there. Eq. (13) keeps velocities bounded and is C¹ at
``2σ_crit``, but the handled inverse is not continuous *at* σ = 0 (damped
least squares, ``σ/(σ² + λ²)``, is odd in σ and is). Tested in
``tests/test_pns_solver.py``.

The residual of the task is then ``J J⁺_mod ẋ − ẋ = U (Σ Σ_mod⁻¹ − I) Uᵀ ẋ``,
nonzero only along the critical directions: the price of bounded velocities.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg.lapack as _lapack

from ..errors import InputError
from ..kernel import SIGMA_FLOOR, handle_singular_values, small_svd  # SIGMA_FLOOR: σ_crit's floor, re-exported
from ..kernel import critical_sigma as _critical_sigma
from ..kernel import modify_singular_values as _modify_singular_values

__all__ = [
    "HandledSVD",
    "critical_sigma",
    "modify_singular_values",
    "handled_svd",
    "full_svd",
]

def critical_sigma(sigma: np.ndarray, epsilon: float) -> float:
    """``σ_crit = ε · σ_max`` of eq. (12) (floored at the smallest normal float).

    Computed by :func:`pnskit.kernel.critical_sigma` (the one implementation)."""
    s = np.ascontiguousarray(sigma, dtype=float).reshape(-1)
    return float(_critical_sigma(s, float(epsilon), SIGMA_FLOOR))


def modify_singular_values(sigma: np.ndarray, sigma_crit: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (13): returns ``(σ_mod, modified)``.

    ``modified[a]`` is ``σ_a < 2 σ_crit`` (condition 12); there
    ``σ_mod = σ²/(4σ_crit) + σ_crit``, elsewhere ``σ_mod = σ``. Computed by
    :func:`pnskit.kernel.modify_singular_values` (the one implementation).
    """
    arr = np.ascontiguousarray(sigma, dtype=float)
    smod, mask = _modify_singular_values(arr.reshape(-1), float(sigma_crit))
    return smod.reshape(arr.shape), mask.reshape(arr.shape)


class _SVDWorkspace:
    """Cached LAPACK workspace size for ``dgesvd`` of one matrix shape."""

    _cache: dict[tuple[int, int], int] = {}

    @classmethod
    def lwork(cls, n: int, m: int) -> int:
        key = (n, m)
        if key not in cls._cache:
            work, info = _lapack.dgesvd_lwork(n, m, compute_uv=1, full_matrices=1)
            if info != 0:  # pragma: no cover - LAPACK query failure
                raise RuntimeError(f"dgesvd workspace query failed (info={info})")
            cls._cache[key] = int(work)
        return cls._cache[key]


def full_svd(J: np.ndarray, lwork: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full SVD ``J = U diag(σ) Vt`` by LAPACK ``dgesvd`` (``U`` (n,n), ``Vt`` (m,m)).

    Called directly (not through :func:`numpy.linalg.svd`) to save the Python
    overhead on the hot path; ``lwork`` is the cached workspace size.

    Raises:
        numpy.linalg.LinAlgError: LAPACK did not converge (non-finite input).
    """
    n, m = J.shape
    if lwork is None:
        lwork = _SVDWorkspace.lwork(n, m)
    u, s, vt, info = _lapack.dgesvd(J, compute_uv=1, full_matrices=1, lwork=lwork)
    if info != 0:
        raise np.linalg.LinAlgError(f"SVD of the Jacobian did not converge (LAPACK info={info})")
    return u, s, vt


@dataclass(frozen=True)
class HandledSVD:
    """The SVD of J with eqs. (12)–(13) applied.

    Attributes:
        U: (n, n) left singular vectors.
        sigma: (p,) singular values of J, descending (unmodified).
        sigma_mod: (p,) singular values after eq. (13).
        modified: (p,) bool, ``σ_a < 2σ_crit``.
        sigma_crit: ``ε σ_max``.
        Vt: (m, m) right singular vectors, transposed.
    """

    U: np.ndarray
    sigma: np.ndarray
    sigma_mod: np.ndarray
    modified: np.ndarray
    sigma_crit: float
    Vt: np.ndarray

    @property
    def rank(self) -> int:
        """``p = min(n, m)``: the number of singular values (the modified J always has this rank)."""
        return int(self.sigma.shape[0])

    @property
    def null_space_basis(self) -> np.ndarray:
        """``N = V[:, p:]``, (m, m − p), orthonormal columns, ``J_mod N = 0``."""
        return self.Vt[self.rank :].T

    def pinv(self) -> np.ndarray:
        """The handled pseudo-inverse ``J⁺_mod = V_p Σ_mod⁻¹ Uᵀ``, (m, n)."""
        p = self.rank
        return (self.Vt[:p].T / self.sigma_mod) @ self.U[:, :p].T

    def particular(self, xdot: np.ndarray) -> np.ndarray:
        """``q̇_p = J⁺_mod ẋ`` (eq. 5's particular part with handled σ), (m,)."""
        p = self.rank
        return self.Vt[:p].T @ ((self.U[:, :p].T @ xdot) / self.sigma_mod)


def handled_svd(J: np.ndarray, epsilon: float = 1e-3) -> HandledSVD:
    """SVD of ``J`` with detection (eq. 12) and handling (eq. 13).

    The SVD is :func:`pnskit.kernel.small_svd` (compiled one-sided Jacobi: full,
    orthonormal U and V also at exact singularities), eqs. (12)–(13) are
    :func:`pnskit.kernel.handle_singular_values`.
    """
    J = np.asarray(J, dtype=float)
    if J.ndim != 2:
        raise InputError(f"J must be a 2-D matrix, got shape {J.shape}")
    if not np.isfinite(J).all():
        raise InputError("J has non-finite entries (NaN or infinite)")
    if not (np.isfinite(epsilon) and epsilon > 0):
        raise InputError(f"epsilon must be a positive finite number, got {epsilon!r}")
    U, s, V = small_svd(np.ascontiguousarray(J))
    s_mod, mask, sc = handle_singular_values(s, float(epsilon), SIGMA_FLOOR)
    return HandledSVD(U, s, s_mod, mask, float(sc), np.ascontiguousarray(V.T))
