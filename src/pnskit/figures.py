"""Figures of the paper's kind (matplotlib, PNG, Agg backend).

* :func:`scaling_function` — Fig. 12: the quadratic scaling ``s_i(q_i)`` of
  the joint-limit constraint (eq. 8) with its safety zone in grey.
* :func:`joint_limit_response` — Fig. 13: joint value, velocity and
  acceleration while a joint is braked in its safety zone.
* :func:`singular_values_along` — σ_1 … σ_6 of J (eq. 1) along a motion, one
  panel per method (pseudo-inverse, PNS, PNS + avoidance, …).
* :func:`sigma_min_map` — σ_min/σ_max over a 2-D slice of configuration space
  with the manifolds of the map drawn where they meet the slice.
* :func:`manifold_traces` — the geometry behind the last one: where each
  branch of a manifold meets an axis-aligned slice.

Every function writes a PNG when given ``path`` and returns the matplotlib
``Figure``. matplotlib is imported on first use (``import pnskit`` stays light).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError

__all__ = [
    "ManifoldTrace",
    "joint_limit_response",
    "manifold_traces",
    "scaling_function",
    "sigma_min_map",
    "singular_values_along",
]


def _plt():
    """pyplot, on the Agg backend only when no display backend is available.

    In Jupyter (inline backend) or with a GUI the user's backend is kept; on a
    headless machine without ``MPLBACKEND`` matplotlib already falls back to Agg.
    """
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, dpi: int = 110):
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return fig


def _finite_1d(x, name: str, n: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a numeric 1-D array: {exc}") from None
    if a.ndim != 1 or (n is not None and a.shape != (n,)):
        want = f"({n},)" if n is not None else "(N,)"
        raise InputError(f"{name} must have shape {want}, got {a.shape}")
    if not np.isfinite(a).all():
        bad = np.flatnonzero(~np.isfinite(a))[:8].tolist()
        raise InputError(f"{name} has non-finite entries (NaN or infinite) at {bad}")
    return a


# --------------------------------------------------------------------- Fig. 12
def scaling_function(
    s: Callable[[np.ndarray], np.ndarray] | None = None,
    *,
    zone: float = 0.1,
    limit: float = 0.0,
    span: float | None = None,
    path=None,
):
    """Fig. 12: the scaling ``s_i(q_i)`` near a lower joint limit, safety zone grey.

    Args:
        s: ``q ↦ s(q)`` (vectorised). Default: the joint-limit constraint's
            quadratic (:func:`pnskit.pns.joint_limits.quadratic_scaling`) on
            ``x = (q − limit)/zone``, i.e. the paper's case ``q_l = limit + zone``.
        zone: safety-zone width [rad] (paper: ``q_l = 0.1`` with the limit at 0).
        limit: the joint limit [rad].
        span: plotted range above the limit (default ``2.5·zone``).
        path: PNG to write.
    """
    if not (np.isfinite(zone) and zone > 0):
        raise InputError(f"zone must be a positive finite number, got {zone}")
    if not np.isfinite(limit):
        raise InputError(f"limit must be finite, got {limit}")
    if s is None:
        from .pns.joint_limits import quadratic_scaling

        def s(q):
            return quadratic_scaling((np.asarray(q) - limit) / zone)

    span = 2.5 * zone if span is None else float(span)
    q = np.linspace(limit, limit + span, 400)
    values = _finite_1d(s(q), "s(q)", len(q))
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.axvspan(limit, limit + zone, color="0.85", label="safety zone")
    ax.plot(q, values, color="C0", lw=2)
    ax.axvline(limit, color="k", lw=1)
    ax.set_xlabel(r"$q_i$ [rad]")
    ax.set_ylabel(r"$s_i(q_i)$")
    ax.set_title(f"Quadratic scaling, $q_{{i,l}}$ = {limit + zone:g}, limit at {limit:g}")
    ax.set_xlim(q[0], q[-1])
    ax.set_ylim(-0.05, 1.1)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    return _save(fig, path)


# --------------------------------------------------------------------- Fig. 13
def joint_limit_response(t, q, qdot, qddot, zone: float, limit: float, *, joint: str = "q_i",
                         unit: str = "rad", path=None):
    """Fig. 13: joint value, velocity and acceleration of one joint braked at a limit.

    Args:
        t: (N,) time [s]; q, qdot, qddot: (N,) the joint's value [rad],
            velocity [rad/s] and acceleration [rad/s²].
        zone: safety-zone width [rad]; limit: the limit [rad]. The limit is
            taken as an upper limit when it lies above the motion's mean, else lower.
        joint: the joint's name for labels.
        unit: the joint's unit (``"m"`` for a prismatic joint such as TL).
        path: PNG to write.

    Grey: the safety zone (band on the value plot; on all three, the time
    spans the joint spends inside it).
    """
    t = _finite_1d(t, "t")
    n = len(t)
    q, qdot, qddot = (_finite_1d(a, name, n) for a, name in ((q, "q"), (qdot, "qdot"), (qddot, "qddot")))
    if not (np.isfinite(zone) and zone > 0):
        raise InputError(f"zone must be a positive finite number, got {zone}")
    if not np.isfinite(limit):
        raise InputError(f"limit must be finite, got {limit}")
    upper = limit >= float(np.mean(q))
    z0, z1 = (limit - zone, limit) if upper else (limit, limit + zone)
    inside = (q > z0) if upper else (q < z1)
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(6, 6), sharex=True)
    spans = _runs(inside)
    for ax in axes:
        for a, b in spans:
            ax.axvspan(t[a], t[b], color="0.88", lw=0)
        ax.grid(alpha=0.3)
    axes[0].axhspan(z0, z1, color="0.75", alpha=0.6, lw=0, label="safety zone")
    axes[0].axhline(limit, color="k", lw=1, label="limit")
    axes[0].plot(t, q, color="C0", lw=2)
    axes[0].set_ylabel(f"{joint} [{unit}]")
    axes[0].legend(loc="best", fontsize=8)
    axes[1].plot(t, qdot, color="C1", lw=2)
    axes[1].set_ylabel(rf"$\dot q$ [{unit}/s]")
    axes[2].plot(t, qddot, color="C2", lw=2)
    axes[2].set_ylabel(rf"$\ddot q$ [{unit}/s$^2$]")
    axes[2].set_xlabel("t [s]")
    axes[0].set_title(f"Joint-limit handling of {joint}")
    return _save(fig, path)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges [a, b] of consecutive True entries."""
    out, start = [], None
    for i, m in enumerate(mask):
        if m and start is None:
            start = i
        if not m and start is not None:
            out.append((start, i - 1 if i - 1 > start else i))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out


# ------------------------------------------------------ singular values along
def _log_get(log, name):
    return log.get(name) if isinstance(log, Mapping) else getattr(log, name, None)


def singular_values_along(logs: Mapping[str, object], *, arm=None, frame: str | None = None,
                          title: str | None = None, log_scale: bool = True, path=None):
    """σ_1 … σ_k of the Jacobian along each method's motion, one panel per method.

    Args:
        logs: method name → log with ``t`` (N,) and ``singular_values`` (N, k)
            (or ``q`` (N, nq) and ``arm`` given, to compute them).
        arm: used when a log has no ``singular_values``.
        frame: frame of the Jacobian when computing (default the arm's end frame).
        title: figure title (e.g. the scenario).
        log_scale: logarithmic σ axis (a singularity shows as a dip towards 0).
        path: PNG to write.
    """
    from .validation import as_matrix

    if not logs:
        raise InputError("logs is empty")
    series = {}
    for name, log in logs.items():
        t = _log_get(log, "t")
        if t is None:
            raise InputError(f"log {name!r} has no 't'")
        t = _finite_1d(t, f"{name}.t")
        sv = _log_get(log, "singular_values")
        if sv is None:
            q = _log_get(log, "q")
            if q is None or arm is None:
                raise InputError(f"log {name!r} has no singular_values; give it q and pass arm=")
            Q = as_matrix(q, arm.nq, f"{name}.q")
            fid = arm.frame_id(frame or arm.end_frame)
            sv = np.array([np.linalg.svd(arm.frame_jacobian(qi, fid), compute_uv=False) for qi in Q])
        sv = np.asarray(sv, dtype=float)
        if sv.ndim != 2 or sv.shape[0] != len(t):
            raise InputError(f"{name}.singular_values must have shape ({len(t)}, k), got {sv.shape}")
        sv = as_matrix(sv, sv.shape[1], f"{name}.singular_values")
        series[name] = (t, np.sort(sv, axis=1)[:, ::-1])
    plt = _plt()
    n = len(series)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.4), sharey=True, squeeze=False)
    floor = 1e-6
    for ax, (name, (t, sv)) in zip(axes[0], series.items(), strict=True):
        for i in range(sv.shape[1]):
            ax.plot(t, np.maximum(sv[:, i], floor) if log_scale else sv[:, i], lw=1.5 if i == sv.shape[1] - 1 else 1,
                    color=f"C{i}", label=rf"$\sigma_{i + 1}$")
        ax.set_title(f"{name}  (min σ = {sv[:, -1].min():.2g})", fontsize=10)
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
        if log_scale:
            ax.set_yscale("log")
    axes[0][0].set_ylabel("singular values of J")
    axes[0][-1].legend(loc="lower right", fontsize=7, ncol=2)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)


# ------------------------------------------------------------ manifold traces
@dataclass(frozen=True)
class ManifoldTrace:
    """Where one branch of a manifold meets a 2-D slice.

    Attributes:
        manifold: the manifold's name.
        kind: ``"line"`` (one linear condition involves the slice joints),
            ``"point"`` (two, or a pinned slice joint meeting a relation),
            ``"curve"`` (a nonlinear relation of the complete map, e.g. W0's
            ``g = 0``), or ``"all"`` (the whole slice lies on the branch).
        segments: lines: ((x0, y0), (x1, y1)) pairs clipped to the window;
            points: (x, y) tuples; curves: (M, 2) polylines whose vertices are
            Newton-refined onto the relation; ``"all"``: empty.
        branch: the branch's conditions as text.
    """

    manifold: str
    kind: str
    segments: list
    branch: str


def manifold_traces(manifolds, joint_names: Sequence[str], joint_x: str, joint_y: str, fixed_q,
                    x_range=(-math.pi, math.pi), y_range=(-math.pi, math.pi), tol: float = 1e-9) -> list[ManifoldTrace]:
    """Intersect each branch of each manifold with the slice ``(joint_x, joint_y)`` through ``fixed_q``.

    A branch is a set of conditions ``Σ_j c_j q_j ≡ v (mod 2π)``. On the slice
    only ``x = q[joint_x]`` and ``y = q[joint_y]`` vary: a condition without
    them must already hold at ``fixed_q`` (else the branch misses the slice);
    one with them becomes ``c_x x + c_y y ≡ v − Σ_rest (mod 2π)``, a family of
    parallel lines. One such condition → lines, two → their intersection
    points, none → the whole slice.

    Branches of the complete map's relation families
    (:class:`pnskit.singularity.complete.RelationFamily`: pinned joints plus
    one smooth relation ``f(q) = 0``) are handled too: pins off the slice must
    hold, a pinned slice joint gives a line on which the roots of ``f`` are
    found (bisection), and with no slice joint pinned the zero set of ``f``
    over the slice is traced (contourpy, then Newton-refined vertices).
    """
    names = list(joint_names)
    ix, iy = names.index(joint_x), names.index(joint_y)
    q0 = np.asarray(fixed_q, dtype=float)
    out: list[ManifoldTrace] = []
    two_pi = 2 * math.pi
    for m in manifolds:
        for b in m.branches:
            if hasattr(b, "relation"):  # RelationBranch of the complete map
                tr = _relation_trace(m.name, b, names, ix, iy, q0, x_range, y_range, tol)
                if tr is not None:
                    out.append(tr)
                continue
            lines = []
            ok = True
            for row, v in zip(b.matrix, b.values, strict=True):
                cx, cy = row[ix], row[iy]
                rest = row @ q0 - cx * q0[ix] - cy * q0[iy]
                rhs = v - rest
                if abs(cx) < 1e-15 and abs(cy) < 1e-15:
                    r = (rhs + math.pi) % two_pi - math.pi
                    if abs(r) > tol:
                        ok = False
                        break
                else:
                    lines.append((cx, cy, rhs))
            if not ok:
                continue
            text = b.text()
            if not lines:
                out.append(ManifoldTrace(m.name, "all", [], text))
            elif len(lines) == 1:
                out.append(ManifoldTrace(m.name, "line", _line_segments(*lines[0], x_range, y_range), text))
            elif len(lines) == 2:
                pts = _intersections(lines[0], lines[1], x_range, y_range)
                if pts:
                    out.append(ManifoldTrace(m.name, "point", pts, text))
            else:  # over-determined: keep intersection points that satisfy every condition
                pts = [p for p in _intersections(lines[0], lines[1], x_range, y_range)
                       if all(abs(((cx * p[0] + cy * p[1] - r) + math.pi) % two_pi - math.pi) < 1e-7
                              for cx, cy, r in lines[2:])]
                if pts:
                    out.append(ManifoldTrace(m.name, "point", pts, text))
    return out


def _relation_trace(name, branch, names, ix, iy, q0, x_range, y_range, tol, n: int = 241):
    """Trace of a pinned-joints + relation branch on the slice (see :func:`manifold_traces`)."""
    two_pi = 2 * math.pi
    q = q0.copy()
    slice_pins = {}
    for i, v in branch.pinned:
        if i in (ix, iy):
            slice_pins[i] = v
        elif abs((q[i] - v + math.pi) % two_pi - math.pi) > tol:
            return None
        else:
            q[i] = v
    rel = branch.relation
    text = branch.text(names)

    def f_at(X, Y):
        Q = np.tile(q, (X.size, 1))
        Q[:, ix], Q[:, iy] = X.ravel(), Y.ravel()
        return rel.f(Q).reshape(X.shape)

    reps = {i: _pin_representatives(slice_pins[i], lo, hi)
            for i, (lo, hi) in ((ix, x_range), (iy, y_range)) if i in slice_pins}
    if ix in reps and iy in reps:
        pts = [(x, y) for x in reps[ix] for y in reps[iy] if abs(f_at(np.array([x]), np.array([y]))[0]) < 1e-9]
        return ManifoldTrace(name, "point", pts, text) if pts else None
    if reps:
        on_x = ix in reps
        pts = _roots_on_pinned_lines(f_at, reps[ix] if on_x else reps[iy], on_x,
                                     y_range if on_x else x_range, 4 * n)
        return ManifoldTrace(name, "point", pts, text) if pts else None
    return _relation_contours(name, text, f_at, rel, q, ix, iy, x_range, y_range, n)


def _pin_representatives(v: float, lo: float, hi: float) -> list[float]:
    """The values ``v + 2πk`` inside ``[lo, hi]``."""
    two_pi = 2 * math.pi
    ks = range(int(math.floor((lo - v) / two_pi)) - 1, int(math.ceil((hi - v) / two_pi)) + 2)
    return [v + two_pi * k for k in ks if lo - 1e-12 <= v + two_pi * k <= hi + 1e-12]


def _roots_on_pinned_lines(f_at, values, pinned_is_x: bool, free_range, m: int) -> list[tuple[float, float]]:
    """Roots of ``f`` along each line where the pinned slice joint takes one of ``values``:
    sign changes on an ``m``-point grid of the free coordinate, then bisection."""
    def f_line(v, w):
        X, Y = (np.array([v]), np.array([w])) if pinned_is_x else (np.array([w]), np.array([v]))
        return f_at(X, Y)[0]

    grid = np.linspace(free_range[0], free_range[1], m)
    pts: list[tuple[float, float]] = []
    for v in values:
        fixed = np.full_like(grid, v)
        F = f_at(fixed, grid) if pinned_is_x else f_at(grid, fixed)
        for k in np.flatnonzero(np.sign(F[:-1]) * np.sign(F[1:]) <= 0):
            a, b, fa = grid[k], grid[k + 1], F[k]
            for _ in range(60):
                mid = 0.5 * (a + b)
                fm = f_line(v, mid)
                if (fm > 0) == (fa > 0) and fm != 0:
                    a, fa = mid, fm
                else:
                    b = mid
            root = 0.5 * (a + b)
            p = (float(v), float(root)) if pinned_is_x else (float(root), float(v))
            if not any(abs(p[0] - u) < 1e-7 and abs(p[1] - w) < 1e-7 for u, w in pts):
                pts.append(p)
    return pts


def _relation_contours(name, text, f_at, rel, q, ix, iy, x_range, y_range, n):
    """Zero set of ``f`` over the slice: contourpy's lines, vertices Newton-refined onto f = 0."""
    import contourpy

    xs, ys = np.linspace(x_range[0], x_range[1], n), np.linspace(y_range[0], y_range[1], n)
    X, Y = np.meshgrid(xs, ys)
    F = f_at(X, Y)
    if np.all(np.abs(F) < 1e-12):
        return ManifoldTrace(name, "all", [], text)
    curves = []
    for L in contourpy.contour_generator(xs, ys, F).lines(0.0):
        P = np.array(L, dtype=float)
        for _ in range(8):  # Newton onto f = 0 within the slice: p ← p − f ∇f/‖∇f‖²
            Q = np.tile(q, (len(P), 1))
            Q[:, ix], Q[:, iy] = P[:, 0], P[:, 1]
            fv = rel.f(Q)
            g = rel.grad(Q)[:, [ix, iy]]
            n2 = np.einsum("ij,ij->i", g, g)
            P = P - (np.where(n2 > 1e-24, fv / np.maximum(n2, 1e-24), 0.0))[:, None] * g
        P[:, 0] = np.clip(P[:, 0], *x_range)
        P[:, 1] = np.clip(P[:, 1], *y_range)
        if len(P) >= 2:
            curves.append(P)
    return ManifoldTrace(name, "curve", curves, text) if curves else None


def _line_segments(cx, cy, rhs, x_range, y_range):
    (x0, x1), (y0, y1) = x_range, y_range
    segs = []
    reach = abs(cx) * max(abs(x0), abs(x1)) + abs(cy) * max(abs(y0), abs(y1)) + abs(rhs)
    kmax = int(math.ceil(reach / (2 * math.pi))) + 1
    for k in range(-kmax, kmax + 1):
        r = rhs + 2 * math.pi * k
        if abs(cy) < 1e-15:
            x = r / cx
            if x0 - 1e-12 <= x <= x1 + 1e-12:
                segs.append(((x, y0), (x, y1)))
        else:
            xs = np.array([x0, x1])
            ys = (r - cx * xs) / cy
            # clip to the y window
            if abs(cx) > 1e-15:
                xa, xb = sorted(((r - cy * y0) / cx, (r - cy * y1) / cx))
                lo, hi = max(x0, xa), min(x1, xb)
            else:
                lo, hi = x0, x1
                if not (y0 - 1e-12 <= ys[0] <= y1 + 1e-12):
                    continue
            if hi - lo > 1e-9:  # drop segments that only touch a corner
                segs.append(((lo, (r - cx * lo) / cy), (hi, (r - cx * hi) / cy)))
    return segs


def _intersections(l1, l2, x_range, y_range):
    (x0, x1), (y0, y1) = x_range, y_range
    A = np.array([[l1[0], l1[1]], [l2[0], l2[1]]])
    if abs(np.linalg.det(A)) < 1e-12:
        return []
    kmax = 3
    pts: list[tuple[float, float]] = []
    for k1 in range(-kmax, kmax + 1):
        for k2 in range(-kmax, kmax + 1):
            x, y = np.linalg.solve(A, [l1[2] + 2 * math.pi * k1, l2[2] + 2 * math.pi * k2])
            if x0 - 1e-9 <= x <= x1 + 1e-9 and y0 - 1e-9 <= y <= y1 + 1e-9:
                if not any(abs(x - a) < 1e-9 and abs(y - b) < 1e-9 for a, b in pts):
                    pts.append((float(x), float(y)))
    return pts


# --------------------------------------------------------------- σ_min map
def sigma_map_values(arm, joint_x: str, joint_y: str, fixed_q, n: int = 121, x_range=(-math.pi, math.pi),
                     y_range=(-math.pi, math.pi), frame: str | None = None):
    """``(xs, ys, R)``: ``R[j, i] = σ_min/σ_max`` of J (eq. 1) at ``q[x]=xs[i], q[y]=ys[j]``."""
    q0 = arm.check_q(fixed_q)
    ix, iy = arm.joint_index(joint_x), arm.joint_index(joint_y)
    if ix == iy:
        raise InputError("joint_x and joint_y must differ")
    if n < 2:
        raise InputError(f"n must be ≥ 2, got {n}")
    xs = np.linspace(x_range[0], x_range[1], n)
    ys = np.linspace(y_range[0], y_range[1], n)
    fid = arm.frame_id(frame or arm.end_frame)
    R = np.empty((n, n))
    q = q0.copy()
    for j, y in enumerate(ys):
        q[iy] = y
        for i, x in enumerate(xs):
            q[ix] = x
            s = np.linalg.svd(arm.frame_jacobian(q, fid), compute_uv=False)
            R[j, i] = s[-1] / s[0]
    return xs, ys, R


def sigma_min_map(arm, joint_x: str, joint_y: str, fixed_q, manifolds=None, *, n: int = 121,
                  x_range=(-math.pi, math.pi), y_range=(-math.pi, math.pi), frame: str | None = None,
                  title: str | None = None, path=None):
    """σ_min/σ_max of J over the slice ``(joint_x, joint_y)`` through ``fixed_q``, manifolds drawn.

    Args:
        arm: the arm.
        joint_x, joint_y: the two joints varied (names).
        fixed_q: (nq,) values of all the other joints.
        manifolds: drawn where they meet the slice (:func:`manifold_traces`);
            default :data:`pnskit.singularity.PUBLISHED` (Table 1).
        n: grid points per axis.
        frame: frame of the Jacobian (default the end frame E).
        path: PNG to write.

    Dark = near singular. The map is computed from the SVD of J, the
    manifolds from their conditions: the two agree where they should.
    """
    if manifolds is None:
        from .singularity import PUBLISHED as manifolds
    xs, ys, R = sigma_map_values(arm, joint_x, joint_y, fixed_q, n, x_range, y_range, frame)
    traces = manifold_traces(manifolds, arm.joint_names, joint_x, joint_y, arm.check_q(fixed_q), x_range, y_range)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 5.0))
    im = ax.imshow(R, origin="lower", extent=(xs[0], xs[-1], ys[0], ys[-1]), aspect="auto", cmap="magma",
                   vmin=0, vmax=max(float(R.max()), 1e-12), interpolation="bilinear")
    fig.colorbar(im, ax=ax, label=r"$\sigma_{min}/\sigma_{max}$ of J")
    names = []
    markers = "os^Dv<>ph*"
    for tr in traces:
        if tr.manifold not in names:
            names.append(tr.manifold)
        k = names.index(tr.manifold)
        colour = f"C{(k + 2) % 10}"
        label = tr.manifold if sum(1 for t in traces[: traces.index(tr)] if t.manifold == tr.manifold) == 0 else None
        if tr.kind == "line":
            for (a, b) in tr.segments:
                ax.plot([a[0], b[0]], [a[1], b[1]], color=colour, lw=2, label=label)
                label = None
        elif tr.kind == "curve":
            for P in tr.segments:
                ax.plot(P[:, 0], P[:, 1], color=colour, lw=2, label=label)
                label = None
        elif tr.kind == "point":
            P = np.array(tr.segments)
            ax.plot(P[:, 0], P[:, 1], linestyle="none", marker=markers[k % len(markers)], ms=9, mfc="none",
                    mec=colour, mew=2, label=label)
        else:
            ax.text(0.02, 0.02 + 0.05 * k, f"whole slice on {tr.manifold}", transform=ax.transAxes, color=colour)
    fixed = ", ".join(f"{j}={v:.2g}" for j, v in zip(arm.joint_names, arm.check_q(fixed_q), strict=True)
                      if j not in (joint_x, joint_y))
    unit = {j: ("m" if k == "prismatic" else "rad") for j, k in zip(arm.joint_names, arm.joint_types, strict=True)}
    ax.set_xlabel(f"{joint_x} [{unit[joint_x]}]")
    ax.set_ylabel(f"{joint_y} [{unit[joint_y]}]")
    ax.set_title(title or f"{joint_x}–{joint_y} slice ({fixed})", fontsize=9)
    if names:
        ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    ax.set_xlim(xs[0], xs[-1])
    ax.set_ylim(ys[0], ys[-1])
    return _save(fig, path)
