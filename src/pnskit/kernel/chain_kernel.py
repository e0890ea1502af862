""":class:`ChainKernel`: a Pinocchio serial chain read once into the flat layout of :mod:`.chain`."""

from __future__ import annotations

import numpy as np

from ..errors import ModelError
from ._common import SIGMA_FLOOR
from .batch import jacobians_batch, min_singular_values_batch, singular_values_batch
from .chain import ROW, chain_jacobian, chain_kinematics
from .step import StepBuffer, chain_step_core, chain_step_into


class ChainKernel:
    """A serial chain of 1-DOF joints read from a Pinocchio model, as one flat array.

    Build with :meth:`from_model`. ``chain`` (nj + 1, 35) holds the layout documented
    above :func:`~pnskit.kernel.chain.fk_core`; ``m`` is the number of joints (``model.nv``). Methods take
    validated float64 C-contiguous arrays (not checked).
    """

    __slots__ = ("chain", "m", "frame_id", "name")

    def __init__(self, chain: np.ndarray, frame_id: int = -1, name: str = "") -> None:
        self.chain = np.ascontiguousarray(chain, dtype=np.float64)
        self.m = int(self.chain[-1, 12])
        self.frame_id = int(frame_id)
        self.name = name

    @classmethod
    def from_model(cls, model, frame_id: int, check: bool = True) -> ChainKernel:
        """Read joint placements, axes and kinds and the frame placement from a ``pinocchio.Model``.

        Every joint must be a 1-DOF revolute or prismatic joint (any axis: RX/RY/RZ,
        RevoluteUnaligned, PX/PY/PZ, PrismaticUnaligned; ``nq = nv = 1``) and joint k's
        parent must be joint k − 1. With ``check`` the result is compared with Pinocchio's
        ``computeFrameJacobian`` (LOCAL_WORLD_ALIGNED) and frame placement on random
        configurations.

        Raises:
            ModelError: the model is not such a chain, or the check disagrees (> 1e-9).
        """
        import pinocchio as pin  # noqa: PLC0415 (needed only to read a model)

        if not (0 <= frame_id < len(model.frames)):
            raise ModelError(f"frame index {frame_id} out of range (model has {len(model.frames)} frames)")
        if model.nq != model.nv:
            raise ModelError(f"model has nq={model.nq} ≠ nv={model.nv}; the kernel handles 1-DOF joints only")
        for k in range(1, model.njoints):
            jm = model.joints[k]
            if jm.nq != 1 or jm.nv != 1:
                raise ModelError(f"joint {model.names[k]!r} ({jm.shortname()}) is not a 1-DOF joint "
                                 f"(nq={jm.nq}, nv={jm.nv}); the kernel handles revolute/prismatic joints only")
            if model.parents[k] != k - 1:
                raise ModelError(f"model is not a serial chain (joint {model.names[k]!r} hangs off "
                                 f"{model.names[model.parents[k]]!r})")
        data = model.createData()
        pin.computeJointJacobians(model, data, pin.neutral(model))
        f = model.frames[frame_id]
        parent = int(f.parentJoint)
        chain = np.zeros((parent + 1, ROW))
        for k in range(1, parent + 1):
            jm = model.joints[k]
            S = np.array(pin.getJointJacobian(model, data, k, pin.LOCAL).reshape(6, -1)[:, jm.idx_v])  # (6,) if nv = 1
            lin, ang = S[:3], S[3:]
            if np.linalg.norm(lin) < 1e-12 and abs(np.linalg.norm(ang) - 1.0) < 1e-9:
                kind, a = 0, ang / np.linalg.norm(ang)
            elif np.linalg.norm(ang) < 1e-12 and abs(np.linalg.norm(lin) - 1.0) < 1e-9:
                kind, a = 1, lin / np.linalg.norm(lin)
            elif np.linalg.norm(S) < 1e-12:
                raise ModelError(f"joint {model.names[k]!r} ({jm.shortname()}) has a zero axis: it moves nothing "
                                 "(the URDF's <axis xyz> must be a non-zero vector)")
            else:
                raise ModelError(f"joint {model.names[k]!r} ({jm.shortname()}) is neither revolute nor "
                                 "prismatic (its motion subspace mixes translation and rotation)")
            M = model.jointPlacements[k]
            Rp = np.array(M.rotation)
            row = chain[k - 1]
            row[0:3] = M.translation
            row[3:6] = Rp @ a
            if kind == 0:
                aa = np.outer(a, a)
                sk = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
                row[6:15] = (Rp @ aa).ravel()
                row[15:24] = (Rp - Rp @ aa).ravel()
                row[24:33] = (Rp @ sk).ravel()
            else:
                row[6:15] = Rp.ravel()
            row[33] = kind
            row[34] = jm.idx_q
        chain[parent, 0:3] = f.placement.translation
        chain[parent, 3:12] = np.array(f.placement.rotation).ravel()
        chain[parent, 12] = model.nv
        ck = cls(chain, frame_id, f.name)
        if check:
            ck._check(model, data)
        return ck

    def _check(self, model, data) -> None:
        import pinocchio as pin  # noqa: PLC0415

        rng = np.random.default_rng(12345)
        for _ in range(3):
            q = rng.uniform(-np.pi, np.pi, self.m)
            Jp = pin.computeFrameJacobian(model, data, q, self.frame_id, pin.LOCAL_WORLD_ALIGNED).reshape(6, -1)
            pin.updateFramePlacements(model, data)
            J, pos, rot = self.kinematics(q)
            oMf = data.oMf[self.frame_id]
            err = max(np.abs(J - Jp).max(), np.abs(pos - oMf.translation).max(), np.abs(rot - oMf.rotation).max())
            if not err <= 1e-9:
                raise ModelError(f"compiled kinematics disagree with Pinocchio by {err:.2e} on frame "
                                 f"{self.name!r}: the model has a joint kind the kernel does not handle")

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """J(q), (6, m), LOCAL_WORLD_ALIGNED at the frame origin, linear rows first."""
        return chain_jacobian(q, self.chain)

    def kinematics(self, q: np.ndarray):
        """``(J (6, m), position (3,) [m], rotation (3, 3))`` of the frame."""
        return chain_kinematics(q, self.chain)

    def step_core(self, q, xdot, epsilon, zr, weights, unit, sigma_floor=SIGMA_FLOOR):
        """:func:`chain_step_core`: ``(J, U, s, V, smod, mask, sc, ux, qdot_p, t, qdot_unc, H, g)``."""
        return chain_step_core(q, self.chain, xdot, epsilon, sigma_floor, zr, weights, unit)

    def step_into(self, q, xdot, epsilon, zr, weights, unit, out, sigma_floor=SIGMA_FLOOR) -> float:
        """:func:`chain_step_into` (buffer layout :func:`step_layout`); returns σ_crit."""
        return chain_step_into(q, self.chain, xdot, epsilon, sigma_floor, zr, weights, unit, out)

    def step(self, q, xdot, epsilon, zr, weights, unit, sb: StepBuffer, sigma_floor=SIGMA_FLOOR) -> float:
        """:func:`chain_step_into` into a :class:`StepBuffer` (read the results from its views);
        returns σ_crit."""
        return chain_step_into(q, self.chain, xdot, epsilon, sigma_floor, zr, weights, unit, sb.buf)

    def jacobians(self, Q: np.ndarray):
        """``(J (N, 6, m), positions (N, 3))`` for the rows of ``Q`` (N, m)."""
        return jacobians_batch(Q, self.chain)

    def min_singular_values(self, Q: np.ndarray, parallel: bool = True) -> np.ndarray:
        """σ_min per row of ``Q`` (:func:`min_singular_values_batch`)."""
        return min_singular_values_batch(Q, self.chain, parallel)

    def singular_values(self, Q: np.ndarray) -> np.ndarray:
        """All singular values per row of ``Q`` (:func:`singular_values_batch`)."""
        return singular_values_batch(Q, self.chain)


