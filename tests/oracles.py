"""Independent checks used by several test modules (planned trajectories, σ along logged runs).

None of them calls pnskit.plan: forward kinematics and Jacobians from Pinocchio directly, σ by
numpy's SVD, the envelope by finite differences of the sampled positions, collisions by a
Pinocchio/coal geometry model built here from the URDF and the SRDF.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]


def sigma_ratios(arm, Q, frame: str = "E") -> np.ndarray:
    """σ_min/σ_max of Pinocchio's world-aligned frame Jacobian at each row of Q, numpy SVD."""
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId(frame)
    J = np.array([pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED) for q in Q])
    s = np.linalg.svd(J, compute_uv=False)
    return s[:, -1] / s[:, 0]


def with_midpoints(Q: np.ndarray) -> np.ndarray:
    """The samples and the midpoints between consecutive ones."""
    if len(Q) < 2:
        return Q
    return np.vstack([Q, 0.5 * (Q[1:] + Q[:-1])])


def positions(arm, Q, frame: str = "E") -> np.ndarray:
    """The frame's position [m] by Pinocchio's FK of each row of Q, (N, 3)."""
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId(frame)
    P = np.empty((len(Q), 3))
    for i, q in enumerate(Q):
        pin.framesForwardKinematics(model, data, q)
        P[i] = data.oMf[fid].translation
    return P


def pose_errors(arm, Q, P, R, frame: str = "E") -> tuple[np.ndarray, np.ndarray]:
    """Position [m] and orientation [rad] error of Pinocchio's FK of each row of Q against (P, R)."""
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId(frame)
    ep, er = np.empty(len(Q)), np.empty(len(Q))
    for i, q in enumerate(Q):
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[fid]
        ep[i] = np.linalg.norm(M.translation - P[i])
        er[i] = np.linalg.norm(pin.log3(R[i] @ M.rotation.T))
    return ep, er


def envelope(arm, t, Q) -> tuple[float, float, bool]:
    """(max |Δq/dt|/v, max |Δ²q/dt²|/a, inside the joint limits) of positions sampled every dt."""
    dt = float(t[1] - t[0])
    assert np.allclose(np.diff(t), dt, rtol=0, atol=1e-12), "samples are not one control period apart"
    v = np.abs(np.diff(Q, axis=0)) / dt
    a = np.abs(np.diff(Q, 2, axis=0)) / dt ** 2
    inside = bool(((Q >= arm.lower - 1e-9) & (Q <= arm.upper + 1e-9)).all())
    return float((v / arm.velocity_limit).max()), float((a / arm.acceleration_limit).max()), inside


class Collisions:
    """Coal through Pinocchio, built from the URDF's <collision> elements and the SRDF, plus obstacles."""

    def __init__(self, arm, obstacles=(), urdf=None) -> None:
        import coal

        urdf = ROOT / "robot" / "rtr6.urdf" if urdf is None else urdf
        self.model = arm.model
        self.data = arm.model.createData()
        gm = pin.buildGeomFromUrdf(self.model, str(urdf), pin.GeometryType.COLLISION)
        n_arm = gm.ngeoms
        gm.addAllCollisionPairs()
        pin.removeCollisionPairs(self.model, gm, str(urdf.with_suffix(".srdf")))
        shapes = {"box": lambda s: coal.Box(*s), "sphere": lambda s: coal.Sphere(s[0]),
                  "cylinder": lambda s: coal.Cylinder(s[0], s[1])}
        for k, ob in enumerate(obstacles):
            gid = gm.addGeometryObject(pin.GeometryObject(f"ob{k}", 0, 0, pin.SE3(ob.placement), shapes[ob.kind](ob.size)))
            for i in range(n_arm):
                if gm.geometryObjects[i].parentJoint != 0:
                    gm.addCollisionPair(pin.CollisionPair(i, gid))
        # adjacent joints are never checked (the planner's rule; pinocchio's pairs include them)
        parents = self.model.parents
        for cp in list(gm.collisionPairs):
            ja, jb = gm.geometryObjects[cp.first].parentJoint, gm.geometryObjects[cp.second].parentJoint
            if ja < len(parents) and jb < len(parents) and (parents[ja] == jb or parents[jb] == ja) and (
                    cp.second < n_arm):
                gm.removeCollisionPair(cp)
        self.gm, self.gd = gm, gm.createData()

    def min_distance(self, q) -> float:
        """The smallest distance [m] over the checked pairs at q (coal's distance query)."""
        pin.computeDistances(self.model, self.data, self.gm, self.gd, q)
        return float(min(r.min_distance for r in self.gd.distanceResults))

    def first_hit(self, Q) -> int:
        """Index of the first row of Q in collision (−1: none)."""
        for i, q in enumerate(Q):
            if pin.computeCollisions(self.model, self.data, self.gm, self.gd, q, True):
                return i
        return -1


def pseudo_inverse_min_ratio(arm, reference, q0, rate: float = 500.0, gain: float = 50.0, frame: str = "E") -> float:
    """Min σ_min/σ_max of the pseudo-inverse (numpy lstsq, Pinocchio J) tracking ``reference`` from q0."""
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId(frame)
    dt = 1.0 / rate
    q = np.array(q0, dtype=float)
    worst = 1.0
    for k in range(int(round(reference.duration * rate)) + 1):
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacements(model, data)
        M = data.oMf[fid]
        s = np.linalg.svd(J, compute_uv=False)
        worst = min(worst, s[-1] / s[0])
        p_d, R_d = reference.target(k * dt)
        e = np.concatenate([p_d - M.translation, pin.log3(R_d @ M.rotation.T)])
        q = q + dt * np.linalg.lstsq(J, reference.twist(k * dt) + gain * e, rcond=None)[0]
    return float(worst)


def reachable(arm, position, rotation, ratio_min: float, restarts: int, rng, frame: str = "E") -> bool:
    """Random-restart least squares on the pose of ``frame`` within the joint limits (scipy):
    whether some solution has σ_min/σ_max ≥ ratio_min (numpy SVD)."""
    from scipy.optimize import least_squares

    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId(frame)

    def residual(q):
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[fid]
        return np.concatenate([M.translation - position, pin.log3(M.rotation @ rotation.T)])

    def jacobian(q):
        return pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)

    for _ in range(restarts):
        sol = least_squares(residual, rng.uniform(arm.lower, arm.upper), jac=jacobian, bounds=(arm.lower, arm.upper),
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=60)
        if np.linalg.norm(sol.fun[:3]) < 1e-6 and np.linalg.norm(sol.fun[3:]) < 1e-6:
            s = np.linalg.svd(jacobian(sol.x), compute_uv=False)
            if s[-1] / s[0] >= ratio_min:
                return True
    return False
