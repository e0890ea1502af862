"""The per-step state of an arm: one configuration's kinematics, computed once.

In the spirit of Pink's ``Configuration``: a PNS step evaluates the Jacobian of
eq. (1), the task frame's placement, the SVD of eq. (12) and (in the
avoidance layer) the distance to the singular map of eq. (9) once, and hands
the same :class:`ArmState` to every term — objectives, constraints, the
envelope, the planner's logging. Nothing is recomputed and nothing is cached
across configurations behind the user's back: a new ``q`` is a new state.

The state also carries what the step knows of time: the control period ``dt`` [s], the
previous command ``qdot_prev`` (``None`` for a kinematic query) and the envelope box of this
step's command ``box`` (``None`` without an envelope), set once per step by the solver, so every
term reads the same period and limits (nothing is configured per term). Terms report
per-step findings in :attr:`ArmState.diagnostics` (e.g. the manifolds q lies on); the step's
result carries them — nothing per step is stored on long-lived objects.

Layering: this is the model layer. Higher layers attach what they compute for
this configuration to :attr:`ArmState.memo`, keyed by the object that computed
it (e.g. a :class:`~pnskit.avoidance.SingularityDistance` stores its nearest
point there), so a lower layer never needs to know about them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from .arm import Arm

__all__ = ["ArmState"]


class ArmState:
    """Kinematics of one configuration ``q`` at one task frame, computed on first use.

    Args:
        arm: the arm.
        q: a validated configuration, float64 ``(m,)`` [rad, m]
            (:meth:`ArmState.of` validates for you).
        frame_id: the task frame (default: ``arm.end_frame``).
        jacobian: the frame Jacobian at ``q`` if the caller already has it (6 × m).

    Attributes:
        arm, q, frame_id: as given (``q`` is not copied; do not modify it).
        dt: the control period of the step [s], or ``None`` (a kinematic query).
        qdot_prev: the previous command [rad/s, m/s], or ``None`` (at rest / a query).
        box: ``(lower, upper)``, the envelope box of this step's command [rad/s, m/s], or ``None``
            (no envelope: a kinematic query, the paper's step).

    :attr:`memo` (per-configuration results of higher layers, keyed by their owner) and
    :attr:`diagnostics` (per-step findings of the terms, ``{name: value}``, reported in the result) are
    properties: a compiled step may leave them to be written when first read (:meth:`defer`).
    """

    __slots__ = ("arm", "q", "frame_id", "_memo", "dt", "qdot_prev", "box", "_diagnostics", "_jacobian",
                 "_translation", "_rotation", "_sigma", "_vectors", "_buffer", "_pending")

    def __init__(self, arm: Arm, q: np.ndarray, frame_id: int | None = None,
                 jacobian: np.ndarray | None = None) -> None:
        self.arm = arm
        self.q = q
        self.frame_id = arm.frame_id(arm.end_frame) if frame_id is None else frame_id
        self._memo: dict[Any, Any] = {}
        self.dt: float | None = None
        self.qdot_prev: np.ndarray | None = None
        self.box: tuple[np.ndarray, np.ndarray] | None = None
        self._diagnostics: dict[str, Any] = {}
        #: ``(finish, args)``: ``finish(self, *args)`` writes ``memo`` and ``diagnostics`` when first read
        #: (:meth:`defer`), or None.
        self._pending: tuple[Callable[..., None], tuple] | None = None
        self._jacobian = jacobian
        self._translation: np.ndarray | None = None
        self._rotation: np.ndarray | None = None
        self._sigma: np.ndarray | None = None
        self._vectors: tuple[np.ndarray, np.ndarray] | None = None
        #: ``(buffer, offsets, V)`` of :meth:`set_step_buffer`: placement and U still to be read from it.
        self._buffer: tuple[np.ndarray, tuple[int, ...], np.ndarray] | None = None

    @property
    def memo(self) -> dict[Any, Any]:
        """Per-configuration results of higher layers, keyed by their owner."""
        if self._pending is not None:
            self._settle()
        return self._memo

    @memo.setter
    def memo(self, value: dict[Any, Any]) -> None:
        if self._pending is not None:
            self._settle()
        self._memo = value

    @property
    def diagnostics(self) -> dict[str, Any]:
        """Per-step findings of the terms, ``{name: value}`` (reported in the result)."""
        if self._pending is not None:
            self._settle()
        return self._diagnostics

    @diagnostics.setter
    def diagnostics(self, value: dict[str, Any]) -> None:
        if self._pending is not None:
            self._settle()
        self._diagnostics = value

    def defer(self, finish: Callable[..., None], *args: Any) -> None:
        """Let ``finish(self, *args)`` write this state's :attr:`memo` and :attr:`diagnostics` when one of
        them is first read (a compiled step's findings, which a control loop that does not read them need
        not turn into Python objects); the entries are the same whenever they are made."""
        if self._pending is not None:
            self._settle()
        self._pending = (finish, args)

    def _settle(self) -> None:
        pending = self._pending
        assert pending is not None
        self._pending = None
        pending[0](self, *pending[1])

    def __getstate__(self) -> tuple[None, dict[str, Any]]:
        if self._pending is not None:
            self._settle()
        return None, {name: getattr(self, name) for name in self.__slots__ if hasattr(self, name)}

    @classmethod
    def of(cls, arm: Arm, q: Any, frame: str | None = None) -> ArmState:
        """Validated state: ``q`` checked (shape, finite) and ``frame`` looked up by name."""
        fid = arm.frame_id(arm.end_frame if frame is None else frame)
        return cls(arm, arm.check_q(q), fid)

    @property
    def jacobian(self) -> np.ndarray:
        """Task Jacobian ``J(q)`` of eq. (1), 6 × m, world-aligned, linear rows first."""
        J = self._jacobian
        if J is None:  # one pass gives J and the frame's placement (compiled for a serial chain)
            J, self._translation, self._rotation = self.arm.frame_kinematics(self.q, self.frame_id)
            self._jacobian = J
        return J

    @property
    def has_jacobian(self) -> bool:
        """Whether J has been computed (or given) for this state."""
        return self._jacobian is not None

    def set_kinematics(self, jacobian: np.ndarray, translation: np.ndarray, rotation: np.ndarray) -> None:
        """Record J and the frame placement computed elsewhere for this ``q`` (the solver's
        compiled kinematics), so every term of the step shares them."""
        if self._buffer is not None:
            self._unbuffer()
        self._jacobian, self._translation, self._rotation = jacobian, translation, rotation

    def set_step_buffer(self, jacobian: np.ndarray, sigma: np.ndarray, v: np.ndarray, buffer: np.ndarray,
                        offsets: tuple[int, ...]) -> None:
        """Record J, σ and V of the solver's compiled step, and its buffer, from which the frame
        placement and U are read when first asked for (``offsets``: the translation's, the
        rotation's and U's ``(start, stop)`` in ``buffer``, U 6 × 6 C-ordered; a bare query
        that reads neither does not make those views). As :meth:`set_kinematics` and
        :meth:`set_singular_values` with all of them. A translation offset below 0: the buffer holds no
        placement, the state keeps its own (its J was given, not computed with the buffer)."""
        self._jacobian, self._sigma, self._buffer = jacobian, sigma, (buffer, offsets, v)
        if offsets[0] >= 0:
            self._translation = self._rotation = None
        self._vectors = None

    def _unbuffer(self) -> None:
        """The views :meth:`set_step_buffer` deferred."""
        assert self._buffer is not None
        buf, (p0, p1, r0, r1, u0, u1), v = self._buffer
        self._buffer = None
        if p0 >= 0:
            self._translation, self._rotation = buf[p0:p1], buf[r0:r1].reshape(3, 3)
        self._vectors = (buf[u0:u1].reshape(6, 6), v)

    def _place(self) -> None:
        if self._buffer is not None and self._translation is None:  # else the state kept its own placement
            self._unbuffer()
        if self._translation is None:
            if self._jacobian is None:
                self.jacobian  # noqa: B018 - one pass gives J and the placement
            else:
                arm = self.arm
                pin.forwardKinematics(arm.model, arm.data, self.q)
                oMf = pin.updateFramePlacement(arm.model, arm.data, self.frame_id)
                self._translation, self._rotation = oMf.translation.copy(), oMf.rotation.copy()

    @property
    def translation(self) -> np.ndarray:
        """World position of the task frame's origin [m], (3,)."""
        self._place()
        assert self._translation is not None
        return self._translation

    @property
    def rotation(self) -> np.ndarray:
        """World orientation of the task frame, 3 × 3."""
        self._place()
        assert self._rotation is not None
        return self._rotation

    @property
    def singular_values(self) -> np.ndarray:
        """Singular values of J, descending, ``(min(6, m),)`` (eq. 12's σ)."""
        if self._sigma is None:
            self._sigma = np.linalg.svd(self.jacobian, compute_uv=False)
        return self._sigma

    @property
    def singular_vectors(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(U (6, 6), V (m, m))`` of the SVD ``J = U Σ Vᵀ`` that gave :attr:`singular_values`, when
        the solver recorded them (``None`` otherwise: σ alone was computed)."""
        if self._buffer is not None:
            self._unbuffer()
        return self._vectors

    def set_singular_values(self, sigma: np.ndarray, u: np.ndarray | None = None,
                            v: np.ndarray | None = None) -> None:
        """Record σ(J) computed elsewhere on this state's J (the solver's SVD), to share it; with
        its full ``U`` (6, 6) and ``V`` (m, m) when given."""
        if self._buffer is not None:
            self._unbuffer()
        self._sigma = sigma
        self._vectors = None if u is None or v is None else (u, v)

    def __repr__(self) -> str:
        return f"ArmState(q={np.array2string(self.q, precision=4)}, frame_id={self.frame_id})"
