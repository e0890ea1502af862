"""Forward kinematics and the Jacobian of eq. (1) of a serial chain of 1-DOF joints (flat chain layout)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# Chain layout, one float64 array (nj + 1, 35) (nj: joints up to the frame's parent joint):
#   row k < nj: [0:3] t, the joint placement's translation in the parent joint frame;
#               [3:6] a_p = R_place a, the joint axis in the parent joint frame;
#               [6:15] P0, [15:24] P1, [24:33] P2 (row-major 3×3) with
#               R_place Rot(a, q) = P0 + cos q · P1 + sin q · P2 (revolute, Rodrigues),
#               P0 = R_place (prismatic); [33] kind (0 revolute, 1 prismatic); [34] index in q.
#   row nj:     [0:3] frame translation, [3:12] frame rotation (row-major) in its joint, [12] m.
ROW = 35


# sin and cos of joint angles: Cody–Waite reduction by π/2 in three parts (fdlibm's
# constants: k·PIO2_1 and k·PIO2_2 are exact for |k| < 2²⁰) and fdlibm's minimax polynomials
# on [−π/4, π/4] (≤ 1 ulp against libm); branch-free so LLVM vectorises the loop. |x| ≥ 1e5
# falls back to libm.
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit(cache=True)
def sincos_into(x, s, c):
    """``s = sin x``, ``c = cos x`` elementwise for a 1-D ``x`` (≤ 1 ulp from libm)."""
    big = False
    for i in range(x.shape[0]):
        xi = x[i]
        big |= abs(xi) >= 1e5
        kf = math.floor(xi * 0.63661977236758134308 + 0.5)  # round(x · 2/π)
        r = ((xi - kf * _PIO2_1) - kf * _PIO2_2) - kf * _PIO2_3
        z = r * r
        sr = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
        hz = 0.5 * z
        w = 1.0 - hz
        cr = w + (((1.0 - w) - hz) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
        k = int(kf)
        odd = (k & 1) == 1
        s[i] = (1.0 - float(k & 2)) * (cr if odd else sr)
        c[i] = (1.0 - float((k + 1) & 2)) * (sr if odd else cr)
    if big:
        for i in range(x.shape[0]):
            if abs(x[i]) >= 1e5:
                s[i] = math.sin(x[i])
                c[i] = math.cos(x[i])


@njit(cache=True)
def fk_core(q, cq, sq, chain, J, pos, rot):
    """Forward kinematics and the Jacobian of eq. (1) of a serial chain (``cq``, ``sq``:
    cos and sin of q, used for revolute joints).

    ``o_k = p_{k−1} + R_{k−1} t_k``, ``â_k = R_{k−1} a_p,k``; revolute:
    ``R_k = R_{k−1} R_place Rot(a, q_k)``, ``p_k = o_k``; prismatic: ``R_k = R_{k−1} R_place``,
    ``p_k = o_k + â_k q_k``. Frame: ``p_E = p_j + R_j t_E``, ``R_E = R_j R_f``. Columns in
    world-aligned axes at p_E (Pinocchio's LOCAL_WORLD_ALIGNED), linear rows first:
    revolute ``[â × (p_E − o); â]``, prismatic ``[â; 0]``; columns of joints beyond the
    frame's parent joint are zero. Writes ``J`` (6, m) [m/rad or m/m; rad/rad],
    ``pos`` (3,) [m] and ``rot`` (3, 3).
    """
    nj = chain.shape[0] - 1
    R00 = 1.0
    R01 = 0.0
    R02 = 0.0
    R10 = 0.0
    R11 = 1.0
    R12 = 0.0
    R20 = 0.0
    R21 = 0.0
    R22 = 1.0
    px = 0.0
    py = 0.0
    pz = 0.0
    for r in range(J.shape[0]):
        for c in range(J.shape[1]):
            J[r, c] = 0.0
    for k in range(nj):
        c_ = chain[k]
        tx = c_[0]
        ty = c_[1]
        tz = c_[2]
        ox = px + R00 * tx + R01 * ty + R02 * tz
        oy = py + R10 * tx + R11 * ty + R12 * tz
        oz = pz + R20 * tx + R21 * ty + R22 * tz
        ax_ = c_[3]
        ay_ = c_[4]
        az_ = c_[5]
        ax = R00 * ax_ + R01 * ay_ + R02 * az_
        ay = R10 * ax_ + R11 * ay_ + R12 * az_
        az = R20 * ax_ + R21 * ay_ + R22 * az_
        col = int(c_[34])
        # provisional Jacobian column: the origin o is stored in the linear rows and replaced by
        # â × (p_E − o) once p_E is known
        J[3, col] = ax
        J[4, col] = ay
        J[5, col] = az
        if c_[33] == 0.0:
            J[0, col] = ox
            J[1, col] = oy
            J[2, col] = oz
            cc = cq[col]
            ss = sq[col]
            M00 = c_[6] + cc * c_[15] + ss * c_[24]
            M01 = c_[7] + cc * c_[16] + ss * c_[25]
            M02 = c_[8] + cc * c_[17] + ss * c_[26]
            M10 = c_[9] + cc * c_[18] + ss * c_[27]
            M11 = c_[10] + cc * c_[19] + ss * c_[28]
            M12 = c_[11] + cc * c_[20] + ss * c_[29]
            M20 = c_[12] + cc * c_[21] + ss * c_[30]
            M21 = c_[13] + cc * c_[22] + ss * c_[31]
            M22 = c_[14] + cc * c_[23] + ss * c_[32]
            px = ox
            py = oy
            pz = oz
        else:
            qk = q[col]
            M00 = c_[6]
            M01 = c_[7]
            M02 = c_[8]
            M10 = c_[9]
            M11 = c_[10]
            M12 = c_[11]
            M20 = c_[12]
            M21 = c_[13]
            M22 = c_[14]
            px = ox + ax * qk
            py = oy + ay * qk
            pz = oz + az * qk
        N00 = R00 * M00 + R01 * M10 + R02 * M20
        N01 = R00 * M01 + R01 * M11 + R02 * M21
        N02 = R00 * M02 + R01 * M12 + R02 * M22
        N10 = R10 * M00 + R11 * M10 + R12 * M20
        N11 = R10 * M01 + R11 * M11 + R12 * M21
        N12 = R10 * M02 + R11 * M12 + R12 * M22
        N20 = R20 * M00 + R21 * M10 + R22 * M20
        N21 = R20 * M01 + R21 * M11 + R22 * M21
        N22 = R20 * M02 + R21 * M12 + R22 * M22
        R00 = N00
        R01 = N01
        R02 = N02
        R10 = N10
        R11 = N11
        R12 = N12
        R20 = N20
        R21 = N21
        R22 = N22
    f = chain[nj]
    fx = f[0]
    fy = f[1]
    fz = f[2]
    ex = px + R00 * fx + R01 * fy + R02 * fz
    ey = py + R10 * fx + R11 * fy + R12 * fz
    ez = pz + R20 * fx + R21 * fy + R22 * fz
    pos[0] = ex
    pos[1] = ey
    pos[2] = ez
    rot[0, 0] = R00 * f[3] + R01 * f[6] + R02 * f[9]
    rot[0, 1] = R00 * f[4] + R01 * f[7] + R02 * f[10]
    rot[0, 2] = R00 * f[5] + R01 * f[8] + R02 * f[11]
    rot[1, 0] = R10 * f[3] + R11 * f[6] + R12 * f[9]
    rot[1, 1] = R10 * f[4] + R11 * f[7] + R12 * f[10]
    rot[1, 2] = R10 * f[5] + R11 * f[8] + R12 * f[11]
    rot[2, 0] = R20 * f[3] + R21 * f[6] + R22 * f[9]
    rot[2, 1] = R20 * f[4] + R21 * f[7] + R22 * f[10]
    rot[2, 2] = R20 * f[5] + R21 * f[8] + R22 * f[11]
    for k in range(nj):
        c_ = chain[k]
        col = int(c_[34])
        ax = J[3, col]
        ay = J[4, col]
        az = J[5, col]
        if c_[33] == 0.0:
            rx = ex - J[0, col]
            ry = ey - J[1, col]
            rz = ez - J[2, col]
            J[0, col] = ay * rz - az * ry
            J[1, col] = az * rx - ax * rz
            J[2, col] = ax * ry - ay * rx
        else:
            J[0, col] = ax
            J[1, col] = ay
            J[2, col] = az
            J[3, col] = 0.0
            J[4, col] = 0.0
            J[5, col] = 0.0


@njit(cache=True)
def fk_into(q, chain, J, pos, rot):
    m = q.shape[0]
    cq = np.empty(m)
    sq = np.empty(m)
    sincos_into(q, sq, cq)
    fk_core(q, cq, sq, chain, J, pos, rot)


@njit(cache=True)
def chain_jacobian(q, chain):
    """Jacobian (6, m) of eq. (1) at the chain's frame (LOCAL_WORLD_ALIGNED, linear rows first)."""
    m = q.shape[0]
    J = np.empty((6, m))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    fk_into(q, chain, J, pos, rot)
    return J


@njit(cache=True)
def chain_kinematics(q, chain):
    """``(J (6, m), position (3,) [m], rotation (3, 3))`` of the chain's frame, one pass."""
    m = q.shape[0]
    J = np.empty((6, m))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    fk_into(q, chain, J, pos, rot)
    return J, pos, rot


@njit(cache=True, parallel=True)
def jacobians_parallel(Q, chain, Js, P):
    N = Q.shape[0]
    C = np.empty_like(Q)
    S = np.empty_like(Q)
    sincos_into(Q.reshape(-1), S.reshape(-1), C.reshape(-1))
    for i in prange(N):
        rot = np.empty((3, 3))
        fk_core(Q[i], C[i], S[i], chain, Js[i], P[i], rot)


@njit(cache=True)
def jacobians_serial(Q, chain, Js, P):
    N = Q.shape[0]
    C = np.empty_like(Q)
    S = np.empty_like(Q)
    sincos_into(Q.reshape(-1), S.reshape(-1), C.reshape(-1))
    rot = np.empty((3, 3))
    for i in range(N):
        fk_core(Q[i], C[i], S[i], chain, Js[i], P[i], rot)


