"""Classic inverse differential kinematics baselines behind the PNS interface.

All three share ``step(q, xdot, z_r=None, constraints=()) -> StepResult`` with
:class:`~pnskit.pns.solver.PNS` and differ only in the inverse used. They
*cannot enforce* constraint rows: rows proposed by constraints are evaluated
on the result and reported in ``dropped_constraints`` (reason
``"unsupported"``, status ``ROWS_DROPPED``), so a comparison shows what PNS enforces and they do not.

* :class:`PseudoInverse` — ``q̇ = J⁺ ẋ``, Moore–Penrose from the SVD with the
  raw reciprocals ``1/σ`` (``rcond = 0`` by default: no truncation, which is the
  "plain" pseudo-inverse whose velocities grow without bound near a
  singularity and are not finite at an exact one; a positive ``rcond`` gives
  the truncated, discontinuous variant).
* :class:`DampedLeastSquares` — ``q̇ = Jᵀ(JJᵀ + λ²I)⁻¹ẋ = Σ σ_a/(σ_a² + λ²) v_a u_aᵀ ẋ``
  (Nakamura & Hanafusa 1986; Wampler 1986) with the variable damping of
  Maciejewski & Klein (1988): ``λ² = 0`` if ``σ_min ≥ ε_r``, else
  ``λ² = (1 − (σ_min/ε_r)²) λ_max²``; ``ε_r`` (the size of the singular region)
  and ``λ_max`` are in the units of σ. ``‖q̇‖ ≤ ‖ẋ‖/(2λ)`` when damped.
* :class:`GradientProjection` — eq. (5), Liégeois (1977):
  ``q̇ = J⁺ẋ + α N_proj h`` with ``N_proj = I − J⁺J`` (built as ``N Nᵀ`` from
  the same SVD) and ``h`` the sum of the preferences (e.g. the posture
  preference of :class:`~pnskit.pns.configuration_control.ConfigurationControl`,
  ``h = −∇Q`` in its linear range), plus ``z_r`` if given (taken as ``h``, B = I).

For :class:`PseudoInverse` and :class:`DampedLeastSquares` a given ``z_r`` or
preference is added the same way (null-space projection, α = 1), so every
baseline answers the same call.

FSP (full space parameterization, Pin et al.) is not implemented: a faithful
version needs the paper's [9] construction of the m − n + 1 particular
solutions from square sub-Jacobians and the ``βᵀt = e`` normalisation of eq. (7),
which the text here does not specify enough to reproduce.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import scipy.linalg.lapack as _lapack

from ..arm import Arm
from ..errors import InputError
from ..validation import as_vector, fast_norm, is_clean_vector
from .constraint import Constraint, as_constraint, rows_of
from .handling import _SVDWorkspace
from .outcome import DropReason, StepDiagnostics, step_status
from .solver import Preference, StepResult

__all__ = ["PseudoInverse", "DampedLeastSquares", "GradientProjection"]


class _Baseline:
    """Shared input handling, SVD and result packing."""

    name = "baseline"

    def __init__(self, arm: Arm, frame: str | None = None, preferences: Iterable[Preference] = (),
                 alpha: float = 1.0) -> None:
        self.arm = arm
        self.frame = arm.end_frame if frame is None else frame  # the arm's end frame by default
        self._fid = arm.frame_id(self.frame)
        self._m = arm.nq
        self.p = min(6, arm.nq)
        self.preferences = list(preferences)
        if not (math.isfinite(alpha)):
            raise InputError(f"alpha must be finite, got {alpha!r}")
        self.alpha = float(alpha)
        self._lwork = _SVDWorkspace.lwork(arm.nq, 6)

    def _inverse_gains(self, s: np.ndarray) -> np.ndarray:
        """Per singular value, the factor multiplying ``u_aᵀẋ`` (1/σ for the pseudo-inverse)."""
        raise NotImplementedError

    def step(self, q, xdot, z_r=None, constraints: Iterable[Constraint] = ()) -> StepResult:
        """Joint velocity for the twist ``xdot`` (same contract as :meth:`PNS.step`)."""
        q = _checked(q, self._m, "q")
        xdot = _checked(xdot, 6, "xdot")
        h = None if z_r is None else _checked(z_r, self._m, "z_r")
        for pref in self.preferences:
            pv = _checked(np.asarray(pref(q), dtype=float), self._m, "preference output")
            h = pv if h is None else h + pv
        J = self.arm.frame_jacobian(q, self._fid)
        # SVD of Jᵀ (no copy of the C-ordered J): LAPACK's u is V, its vt is Uᵀ.
        v, s, ut, info = _lapack.dgesvd(J.T, compute_uv=1, full_matrices=1, lwork=self._lwork)
        if info != 0:  # pragma: no cover
            u_, s, vt_ = np.linalg.svd(J)
            v, ut = vt_.T, u_.T
        p = self.p
        N = v[:, p:]
        if s.item(p - 1) > 0.0 and math.isfinite(fast_norm(xdot)):
            qp_ = v[:, :p].dot(ut[:p].dot(xdot) * self._inverse_gains(s))
        else:  # exact zero singular value: the raw pseudo-inverse is not finite (reported as is)
            with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
                qp_ = v[:, :p].dot(ut[:p].dot(xdot) * self._inverse_gains(s))
        if h is not None:
            t = self.alpha * N.T.dot(h)
            qdot = qp_ + N.dot(t)
        else:
            t = np.zeros(N.shape[1])
            qdot = qp_
        dropped: list[str] = []
        for c in map(as_constraint, constraints):
            for rows in rows_of(c.rows(q, qdot), self._m, c):
                dropped.extend(rows.labels)
        d = StepDiagnostics(solver=self.name, drop_reasons=(DropReason.UNSUPPORTED,) * len(dropped))
        return StepResult(
            qdot=qdot, qdot_particular=qp_, qdot_unconstrained=qdot, null_space_basis=N, t=t,
            singular_values=s, singular_values_modified=s, modified=np.zeros(p, dtype=bool),
            sigma_crit=0.0, jacobian=J, xdot=xdot, status=step_status(d, 1.0), dropped_constraints=tuple(dropped),
            diagnostics=d,
        )


def _checked(value, size: int, name: str) -> np.ndarray:
    """Fast path for finite float arrays of the right shape; :func:`as_vector` otherwise."""
    if is_clean_vector(value, (size,)):
        return value
    return as_vector(value, size, name)


class PseudoInverse(_Baseline):
    """``q̇ = J⁺ẋ`` (plus null-space projection of ``z_r``/preferences if given).

    Args:
        rcond: singular values ``σ ≤ rcond · σ_max`` are treated as zero
            (their reciprocal replaced by 0); 0 (default) keeps all reciprocals.
    """

    name = "pinv"

    def __init__(self, arm: Arm, frame: str | None = None, rcond: float = 0.0,
                 preferences: Iterable[Preference] = ()) -> None:
        super().__init__(arm, frame, preferences)
        self.rcond = float(rcond)

    def _inverse_gains(self, s: np.ndarray) -> np.ndarray:
        if self.rcond > 0:
            return np.where(s > self.rcond * s[0], 1.0 / np.where(s > 0, s, 1.0), 0.0)
        return 1.0 / s


class DampedLeastSquares(_Baseline):
    """Damped least squares with Maciejewski–Klein variable damping.

    Args:
        lambda_max: largest damping factor λ_max [σ units].
        region: ε_r, the smallest singular value below which damping starts [σ units].
    """

    name = "dls"

    def __init__(
        self,
        arm: Arm,
        frame: str | None = None,
        lambda_max: float = 0.05,
        region: float = 0.05,
        preferences: Iterable[Preference] = (),
    ) -> None:
        super().__init__(arm, frame, preferences)
        if not (lambda_max > 0 and region > 0 and math.isfinite(lambda_max) and math.isfinite(region)):
            raise InputError("lambda_max and region must be positive and finite")
        self.lambda_max = float(lambda_max)
        self.region = float(region)

    def damping(self, sigma_min: float) -> float:
        """λ² of the variable damping rule (0 outside the singular region)."""
        if sigma_min >= self.region:
            return 0.0
        return (1.0 - (sigma_min / self.region) ** 2) * self.lambda_max**2

    def _inverse_gains(self, s: np.ndarray) -> np.ndarray:
        lam2 = self.damping(float(s[-1]))
        if lam2 == 0.0:
            return 1.0 / s
        return s / (s * s + lam2)


class GradientProjection(_Baseline):
    """Eq. (5): ``q̇ = J⁺ẋ + α (I − J⁺J) h``, ``h = Σ pref(q)`` (+ ``z_r``).

    Args:
        preferences: the joint-velocity preferences giving ``h`` (e.g. a
            :class:`ConfigurationControl`, the same posture gradient PNS uses).
        alpha: the scaling factor α.
        rcond: as for :class:`PseudoInverse`.
    """

    name = "gradient_projection"

    def __init__(
        self,
        arm: Arm,
        preferences: Iterable[Preference] = (),
        alpha: float = 1.0,
        frame: str | None = None,
        rcond: float = 0.0,
    ) -> None:
        super().__init__(arm, frame, preferences, alpha)
        self.rcond = float(rcond)

    _inverse_gains = PseudoInverse._inverse_gains
