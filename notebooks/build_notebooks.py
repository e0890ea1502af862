"""Build the tutorial notebooks of ``notebooks/`` from code: ``.venv/bin/python notebooks/build_notebooks.py``.

The notebooks are generated (unexecuted, no outputs) so that they are
reviewable as plain Python here and stay small in git. They are executed when
the documentation is built (``make docs``, part of ``make test``: myst-nb runs
every cell, an error fails the build, and the site shows the outputs and
figures); one alone runs with::

    .venv/bin/pytest --nbmake notebooks/04_other_robots.ipynb -p no:xdist

1. ``01_arm_and_singularity_map.ipynb`` — the arm, eqs. (1)–(3), Table 1, the
   decomposition of section 3, the complete map, σ_min maps.
2. ``02_pns_detection_handling.ipynb`` — eqs. (12)–(13), the PNS step, the
   criterion (6)–(7) against a KKT solve, an exact L2 singularity, joint
   limits (eq. 8, Figs. 12–13).
3. ``03_avoidance.ipynb`` — the distance layer (eqs. 9–11) and scenario (a)/(d).
4. ``04_other_robots.ipynb`` — singular families of UR5 and Panda; the maps of UR5, Panda
   and xArm7 (``map_arm``) and avoidance with the maps of Panda and xArm7.
5. ``05_planning_on_the_map.ipynb`` — global planning (``pnskit.plan``): a Cartesian path the
   local planner cannot keep, planned around the map and around an obstacle, tracked with PNS,
   executed in MuJoCo and shown in meshcat; a joint-space motion around the map.

Cell ids are deterministic (``<notebook>-<index>``), so rebuilding an
unchanged generator leaves the files unchanged. ``--check`` exits non-zero
when a committed notebook differs from what this script builds.
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

# Shared first code cell: imports and two small display helpers.
COMMON = '''
import io
import math
import time
from pathlib import Path

import numpy as np
import matplotlib
import matplotlib.pyplot as plt
from IPython.display import IFrame, Image, Markdown, display

import pnskit
from pnskit import figures

np.set_printoptions(precision=4, suppress=True, linewidth=110)
OUT = Path("out")  # exported HTML/PNG (git-ignored)
OUT.mkdir(exist_ok=True)


def table(header, rows, fmt="{:.4g}"):
    """A Markdown table; floats formatted with ``fmt``."""
    def cell(c):
        text = fmt.format(c) if isinstance(c, (float, np.floating)) else str(c)
        return text.replace("|", "\\\\|")
    lines = ["| " + " | ".join(cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows]
    return Markdown("\\n".join(lines))


def show(fig):
    """Display a matplotlib figure as PNG (whatever the backend) and free it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    display(Image(data=buf.getvalue(), format="png"))
'''


def _md(text: str):
    return new_markdown_cell(textwrap.dedent(text).strip("\n"))


def _code(text: str):
    return new_code_cell(textwrap.dedent(text).strip("\n"))


def notebook(cells: list) -> nbformat.NotebookNode:
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"display_name": "Python 3", "language": "python", "name": "python3"}
    nb.metadata["language_info"] = {"name": "python"}
    return nb


# ===================================================================== 01
def nb01() -> list:
    return [
        _md(r"""
        # 1 · The arm, its kinematics and the singularity map

        This notebook follows sections 2–3 of the paper (*Mapping, detection and handling of
        singularities for kinematically redundant serial manipulators*) on the bundled 8-DOF
        RTR⁶ arm: joints TR (turret), TL (tower lift, prismatic), SH, UA, EL, LA (the "arm") and
        WT, WP (the Euler wrist together with LA).

        The starting point is the differential kinematic model, eq. (1):

        $$\dot{\mathbf x} = \mathbf J(\mathbf q)\,\dot{\mathbf q},\qquad
        \mathbf J = \begin{bmatrix}\mathbf d_0 & \cdots & \mathbf d_{m-1}\\ \mathbf t_0 & \cdots & \mathbf t_{m-1}\end{bmatrix}$$

        pnskit's convention: linear rows first, world-aligned axes at the origin of a frame
        (Pinocchio's `LOCAL_WORLD_ALIGNED`), metres, radians, seconds.
        """),
        _code(COMMON + '''
from pnskit.singularity import PUBLISHED, arm_lengths, classify, relative_sigma_min, verify_manifold
from pnskit.singularity.complete import COMPLETE, MISSING
'''),
        _code('''
arm = pnskit.load_arm()
print(arm)
unit = {"revolute": "rad", "prismatic": "m"}
table(["#", "joint", "type", "lower", "upper", "velocity limit", "unit"],
      [(i, j, k, lo, hi, v, unit[k]) for i, (j, k, lo, hi, v) in
       enumerate(zip(arm.joint_names, arm.joint_types, arm.lower, arm.upper, arm.velocity_limit))])
'''),
        _md(r"""
        ## Key points O, A, B, C, E

        O is the shoulder, A the elbow, B the lower-arm point, C the wrist centre and E the end
        point (Fig. 1). At **q = 0** the arm is stretched; the lengths d3 = |OA|, d4 = |AB|,
        d5 = |BC|, d8 = |CE| are read off the model (L4's elbow angle in Table 1 depends on d3/d4).
        """),
        _code('''
q_zero = np.zeros(arm.nq)
P = {f: arm.position(q_zero, f) for f in "OABCE"}
display(table(["point", "x [m]", "y [m]", "z [m]"], [(f, *p) for f, p in P.items()]))
lengths = arm_lengths(arm)
lengths
'''),
        _md(r"""
        ## Jacobians at E and C

        Both frames belong to the last body, so they share the angular velocity ω, and
        $\mathbf v_E = \mathbf v_C + \boldsymbol\omega \times (E - C)$. In matrix form

        $$\mathbf J_E = \begin{bmatrix}\mathbf I & -[E-C]_\times\\ \mathbf 0 & \mathbf I\end{bmatrix}\mathbf J_C .$$

        We check this numerically at a random configuration, and check eq. (1) itself against
        central differences of the forward kinematics (independent of Pinocchio's Jacobian).
        """),
        _code('''
import pinocchio as pin

q = arm.random_configuration(1)
J_E, J_C = arm.jacobian(q, "E"), arm.jacobian(q, "C")
r = arm.position(q, "E") - arm.position(q, "C")
T = np.block([[np.eye(3), -pin.skew(r)], [np.zeros((3, 3)), np.eye(3)]])
err_EC = np.abs(J_E - T @ J_C).max()
print(f"max |J_E - T J_C| = {err_EC:.2e}")
assert err_EC < 1e-12

h = 1e-6
J_fd = np.empty((6, arm.nq))
for k in range(arm.nq):
    e = np.zeros(arm.nq); e[k] = h
    Mp, Mm = arm.placement(q + e), arm.placement(q - e)
    J_fd[:3, k] = (Mp.translation - Mm.translation) / (2 * h)
    J_fd[3:, k] = pin.log3(Mp.rotation @ Mm.rotation.T) / (2 * h)
err_fd = np.abs(J_E - J_fd).max()
print(f"max |J_E - finite differences| = {err_fd:.2e}")
assert err_fd < 1e-6
J_E
'''),
        _md(r"""
        ## Singular values and manipulability (eqs. 2–3)

        A configuration is singular when $\operatorname{rank}\mathbf J(\mathbf q) < n$ (eq. 2),
        equivalently when Yoshikawa's manipulability vanishes (eq. 3):

        $$S := \sqrt{\det(\mathbf J\mathbf J^T)} = \prod_a \sigma_a = 0 .$$

        `Arm.manipulability` computes it as ∏σ; below it is compared with the determinant. The
        stretched pose q = 0 is singular (SH = UA = EL = 0 is manifold L2, and more).
        """),
        _code('''
rows = []
for label, qq in (("random q", q), ("q = 0", q_zero)):
    s = arm.singular_values(qq)
    J = arm.jacobian(qq)
    S_det = math.sqrt(max(np.linalg.det(J @ J.T), 0.0))
    rows.append((label, np.array2string(s, precision=3), arm.manipulability(qq), S_det, s[-1] / s[0], classify(qq)))
    assert abs(arm.manipulability(qq) - S_det) <= 1e-9 * max(1.0, S_det)
table(["configuration", "σ₁ … σ₆", "S = ∏σ", "√det(JJᵀ)", "σ_min/σ_max", "classify"], rows)
'''),
        _md(r"""
        ## Table 1: the published manifolds

        Section 3 splits the problem with the *arm/wrist decomposition* at the wrist centre C:

        * **Case 1 (L1–L4)** — the positioning block $[\mathbf d_0 \dots \mathbf d_4]$ at C loses
          rank: C has no linear motion reserve, whatever the wrist does.
        * **Case 2 (A1–A6)** — the wrist is singular (WT ∈ {0, ±π}, the LA and WP axes coincide,
          $[\mathbf t_5\dots\mathbf t_7]$ singular) *and* no joint of {TR, SH, UA, EL} can replace the
          lost wrist direction. Eq. (4):
          $(WT \in \{0, \pm\pi\}) \wedge (\text{no replacement joint} \vee \text{C has no radial reserve}) \Rightarrow \det(\mathbf J\mathbf J^T) = 0$.

        `PUBLISHED` holds the ten rows as executable rules (unions of branches of linear
        conditions mod 2π). `subspace` is the joint subspace S in which the manifold shrinks to
        points — the S of eq. (9) used for distances in notebook 3.
        """),
        _code('''
table(["name", "case", "rule (Table 1)", "subspace S", "branches", "dim", "source"],
      [(m.name, m.kind, m.rule, ", ".join(m.subspace), len(m.branches), m.dimension, m.source) for m in PUBLISHED])
'''),
        _md(r"""
        ### Classification

        `classify(q)` names the manifolds q lies on (angles wrapped, tolerance 1e-6 rad). The
        L2 configuration below is the one scenario (a) of notebook 3 passes through (Fig. 7);
        the A3 one is scenario (b)'s.
        """),
        _code('''
examples = {
    "L2 (Fig. 7)": np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.4, 1.0, 0.2]),
    "A3": np.array([0.0, 0.3, 0.0, np.pi / 2, 0.8, np.pi / 2, 0.0, 0.2]),
    "random": arm.random_configuration(3),
}
table(["configuration", "classify", "σ_min/σ_max (SVD)"],
      [(k, classify(v) or "[] (regular)", relative_sigma_min(arm, v)[0]) for k, v in examples.items()])
'''),
        _md(r"""
        ### Sampling and numerical verification

        `Manifold.sample` draws members (free joints uniform, every branch in turn);
        `verify_manifold` checks each member against the SVD of J at E: the worst
        σ_min/σ_max must be rounding noise (≤ 1e-9). Random configurations, for comparison,
        stay many orders of magnitude above that threshold.
        """),
        _code('''
checks = [verify_manifold(arm, m, samples=40, rng=i) for i, m in enumerate(PUBLISHED)]
display(table(["manifold", "samples", "branches", "worst σ_min/σ_max", "verified"],
              [(c.name, c.samples, c.branches, c.worst_ratio, c.verified) for c in checks], fmt="{:.2e}"))
assert all(c.verified for c in checks)
regular = relative_sigma_min(arm, arm.random_configuration(0, 300))
print(f"300 random configurations: smallest σ_min/σ_max = {regular.min():.2e} (threshold {checks[0].threshold:.0e})")
'''),
        _md(r"""
        ## The decomposition on L- and A-manifolds

        `arm.decomposition(q)` returns the two blocks of J at C that the case analysis looks at:
        `positioning` = $[\mathbf d_0\dots\mathbf d_4]$ (3×5) and `wrist` = $[\mathbf t_5\dots\mathbf t_7]$ (3×3).
        The table shows their singular values:

        * on **L2** the positioning block has rank 2 (C cannot move radially) → J singular;
        * on **A3** the wrist block has rank 2 and no replacement joint exists → J singular;
        * with **WT = 0 at a generic configuration** the wrist block is singular too, but a
          replacement joint exists (eq. 4), so the 8-DOF arm as a whole is *not* singular —
          the effect of kinematic redundancy the paper stresses.
        """),
        _code('''
q_wt0 = arm.random_configuration(5)
q_wt0[arm.joint_index("WT")] = 0.0
cases = {"L2": examples["L2 (Fig. 7)"], "A3": examples["A3"], "WT = 0, generic": q_wt0}
rows = []
for label, qq in cases.items():
    dec = arm.decomposition(qq)
    sp = np.linalg.svd(dec["d0…d4"], compute_uv=False)
    sw = np.linalg.svd(dec["t5…t7"], compute_uv=False)
    rows.append((label, np.array2string(sp, precision=3), np.array2string(sw, precision=3),
                 relative_sigma_min(arm, qq)[0], classify(qq, complete=True) or "[]"))
display(table(["q", "σ of d0…d4 (at C)", "σ of t5…t7", "σ_min/σ_max of J", "classify (complete)"], rows, fmt="{:.2e}"))
print("positioning joints:", dec.positioning_joints, " wrist joints:", dec.wrist_joints)
assert relative_sigma_min(arm, q_wt0)[0] > 1e-6   # wrist singular, arm regular
'''),
        _md(r"""
        ## The complete map: what Table 1 misses

        `pnskit.singularity.complete` derives the Case-2 singularities exactly (sympy, Gröbner
        reduction in `symbolic.py`). With the wrist singular (WT ∈ {0, ±π}) the missing angular
        direction is n = w × t_WT; removing the wrist columns,
        rank J = 2 + rank M with a 4×5 matrix M, and J is singular iff all four 3×3 minors of the
        reduced 3×4 matrix vanish. With g = sin LA cos UA + sin UA cos EL cos LA this gives four
        families, each pinning one joint besides WT and imposing **one nonlinear relation**:

        | family | pinned | relation |
        |---|---|---|
        | W0 | SH ∈ {0, ±π} | g = 0 |
        | W90 | SH = ±π/2 | d3·g + d4 sin EL cos LA = 0 |
        | WE0 | EL = 0 | d3 d5 sin UA sin(UA+LA) = d4(d4+d5) sin SH cos SH sin LA |
        | WEπ | EL = ±π | d3 d5 sin UA sin(UA−LA) = d4(d4−d5) sin SH cos SH sin LA |

        These are 5-dimensional in configuration space (codimension 3, what a rank drop of a
        6×8 matrix generically has). Table 1's A1–A6 pin four joints and are only thin slices
        of them (A2, A3, A5 ⊂ W0; A4, A6 ⊂ W90; A1 ⊂ WE0 ∩ WEπ). `COMPLETE` = Table 1 + these four.
        """),
        _code('''
table(["family", "rule", "contains", "dim", "branches"],
      [(f.name, f.rule, f.note, f.dimension, len(f.branches)) for f in MISSING])
'''),
        _md(r"""
        Members of the W families are singular by the SVD, yet almost none of them is on a
        Table 1 manifold: `classify(q)` (Table 1) returns nothing, `classify(q, complete=True)`
        recognises them.
        """),
        _code('''
rows = []
for i, fam in enumerate(MISSING):
    Q = fam.sample(40, rng=10 + i)
    ratio = relative_sigma_min(arm, Q)
    on_table1 = sum(bool(classify(qq)) for qq in Q)
    on_complete = sum(fam.name in classify(qq, complete=True) for qq in Q)
    rows.append((fam.name, len(Q), ratio.max(), on_table1, on_complete))
    assert ratio.max() <= 1e-9 and on_complete == len(Q)
table(["family", "samples", "worst σ_min/σ_max", "on a Table 1 manifold", "classified (complete)"], rows, fmt="{:.2e}")
'''),
        _md(r"""
        ## σ_min maps over 2-D slices

        `figures.sigma_min_map` evaluates σ_min/σ_max of J over a slice of configuration space
        (dark = near singular) and draws where the manifolds of a map meet the slice: the SVD and
        the rules must agree. First the UA–EL slice at SH = 0 with Table 1 (L2 needs
        UA, EL ∈ {0, ±π}; L1 would need SH = 0 with UA = EL = ±π/2):
        """),
        _code('''
q_slice = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.5, 0.6, 0.0])
show(figures.sigma_min_map(arm, "UA", "EL", q_slice, n=81, path=OUT / "sigma_min_map_UA_EL.png"))
'''),
        _md(r"""
        The UA–LA slice at SH = 0, EL = 0.5, WT = 0 with the complete map: Table 1 only has the
        isolated A3 points (UA = LA = ±π/2), while the dark valley of the SVD follows W0's
        curve g = 0 through them. The last cell checks the traced curve against the SVD.
        """),
        _code('''
q_wrist = np.array([0.0, 0.1, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
show(figures.sigma_min_map(arm, "UA", "LA", q_wrist, COMPLETE, n=81, path=OUT / "sigma_min_map_UA_LA_complete.png"))
'''),
        _code('''
traces = figures.manifold_traces(COMPLETE, arm.joint_names, "UA", "LA", q_wrist, (-np.pi, np.pi), (-np.pi, np.pi))
curve = np.vstack([P for tr in traces if tr.kind == "curve" for P in tr.segments])
Q = np.tile(q_wrist, (len(curve), 1))
Q[:, arm.joint_index("UA")], Q[:, arm.joint_index("LA")] = curve[:, 0], curve[:, 1]
worst = relative_sigma_min(arm, Q).max()
print(f"{len(curve)} points on the traced W0 curve; worst σ_min/σ_max there = {worst:.1e}")
assert worst < 1e-8
'''),
        _md(r"""
        ## Optional: the singular gallery in meshcat

        One configuration per Table 1 row and per complete-map family, exported as a standalone
        HTML page (no server, no network; open it in a browser). `serve=False` records the scene
        in-process, so this runs without a browser.
        """),
        _code('''
from pnskit.viewer import ArmViewer

viewer = ArmViewer(arm, serve=False)
viewer.show_gallery()
html = viewer.export_html(OUT / "gallery.html", title="pnskit: singular gallery")
print(f"wrote {html} ({html.stat().st_size / 1e6:.1f} MB)")
IFrame(str(html), width=900, height=500)
'''),
    ]


# ===================================================================== 02
def nb02() -> list:
    return [
        _md(r"""
        # 2 · PNS: detection, handling and joint limits

        PNS (*Parameterization through Null Space*, section 4, Fig. 14) solves the inverse
        differential kinematics of a redundant arm in three steps:

        1. full SVD $\mathbf J = \mathbf U\boldsymbol\Sigma\mathbf V^T$ — **detection** (eq. 12) and **handling** (eq. 13) of small σ;
        2. particular solution $\dot{\mathbf q}_p = \mathbf V_p\boldsymbol\Sigma_{mod}^{-1}\mathbf U^T\dot{\mathbf x}$ and the orthonormal
           null-space basis $\mathbf N = \mathbf V_{[:,p:]}$, so every candidate is $\dot{\mathbf q} = \dot{\mathbf q}_p + \mathbf N\mathbf t$;
        3. the criterion (6) $\min \tfrac12\|\mathbf B\dot{\mathbf q} - \mathbf z_r\|^2$ over $\mathbf t$, with equality constraints (7)
           (joint limits, eq. 8; safety spheres, eq. 11).
        """),
        _code(COMMON + '''
from pnskit.pns import ConstraintRows, JointLimits, handled_svd, modify_singular_values, quadratic_scaling
from pnskit.planner import Planner
from pnskit.scenarios import make_scenario, make_solver

arm = pnskit.load_arm()
'''),
        _md(r"""
        ## Detection and handling (eqs. 12–13)

        $$\sigma_a < 2\sigma_{crit},\quad \sigma_{crit} := \varepsilon\,\sigma_{max} \qquad (12)$$
        $$\sigma_{a,mod} := \frac{\sigma_a^2}{4\sigma_{crit}} + \sigma_{crit} \qquad (13)$$

        The quadratic meets σ_mod = σ with equal value (2σ_crit) and slope (1) at σ = 2σ_crit —
        so joint accelerations stay continuous — and never falls below σ_crit, so
        $\|\mathbf J^+_{mod}\dot{\mathbf x}\| \le \|\dot{\mathbf x}\|/\sigma_{crit}$ even at an exact singularity.
        """),
        _code('''
sc_ = 1e-3                      # σ_crit for σ_max = 1, ε = 1e-3
s = np.linspace(0, 4 * sc_, 401)
s_mod, crit = modify_singular_values(s, sc_)
h = 1e-9
left = (modify_singular_values(np.array([2 * sc_ - h]), sc_)[0] - modify_singular_values(np.array([2 * sc_ - 2 * h]), sc_)[0]) / h
right = (modify_singular_values(np.array([2 * sc_ + 2 * h]), sc_)[0] - modify_singular_values(np.array([2 * sc_ + h]), sc_)[0]) / h
print(f"σ_mod(0) = {s_mod[0]:.3g} (= σ_crit), slope left/right of 2σ_crit: {left[0]:.6f} / {right[0]:.6f}")
assert abs(s_mod[0] - sc_) < 1e-15 and abs(left[0] - 1) < 1e-5 and abs(right[0] - 1) < 1e-5
assert np.all(s_mod >= sc_) and np.all(s_mod >= s - 1e-15)

fig, ax = plt.subplots(figsize=(5, 3.2))
ax.plot(s / sc_, s / sc_, "k--", lw=1, label="σ (unmodified)")
ax.plot(s / sc_, s_mod / sc_, lw=2, label="σ_mod, eq. (13)")
ax.axvspan(0, 2, color="0.9", label="critical: σ < 2σ_crit (12)")
ax.set_xlabel("σ / σ_crit"); ax.set_ylabel("σ_mod / σ_crit"); ax.legend(); ax.grid(alpha=0.3)
show(fig)
'''),
        _md(r"""
        `handled_svd(J, epsilon)` applies both equations to the Jacobian. At a configuration
        0.01 rad from L2, one singular value is critical and is propped up; the handled
        pseudo-inverse is bounded by 1/σ_crit.
        """),
        _code('''
q_L2 = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.4, 1.0, 0.2])   # on L2 (Fig. 7)
q_near = q_L2.copy(); q_near[arm.joint_index("EL")] = 0.01
rows = []
for label, qq in (("regular", arm.random_configuration(2)), ("EL = 0.01 (near L2)", q_near), ("on L2", q_L2)):
    H = handled_svd(arm.jacobian(qq), epsilon=1e-3)
    norm_pinv = np.linalg.norm(H.pinv(), 2)
    rows.append((label, np.array2string(H.sigma, precision=3), np.array2string(H.sigma_mod, precision=3),
                 int(H.modified.sum()), H.sigma_crit, norm_pinv, 1 / H.sigma_crit))
    assert norm_pinv <= 1 / H.sigma_crit * (1 + 1e-12)
table(["q", "σ", "σ_mod", "# critical", "σ_crit", "‖J⁺_mod‖₂", "1/σ_crit"], rows, fmt="{:.3g}")
'''),
        _md(r"""
        ## One PNS step and its `StepResult`

        `pnskit.PNS(arm)` (ε = 1e-3, B = I) and one step for a twist of E. The result carries
        every intermediate: the particular part, the null-space basis N (8×2 for the 6-D task
        of an 8-DOF arm), the coordinates t, the (modified) singular values, the constraint
        rows enforced or dropped, and the task error ‖J q̇ − ẋ‖.
        """),
        _code('''
solver = pnskit.PNS(arm)
q = arm.random_configuration(7)
xdot = np.array([0.05, -0.02, 0.03, 0.0, 0.1, 0.0])     # [m/s; rad/s]
res = solver.step(q, xdot)
print(res)
fields = ["qdot", "qdot_particular", "qdot_unconstrained", "t", "singular_values", "singular_values_modified",
          "modified", "sigma_crit", "active_constraints", "dropped_constraints", "qp_status", "task_error"]
display(table(["field", "value"], [(f, np.array2string(np.asarray(getattr(res, f)), precision=4)) for f in fields]))
N = res.null_space_basis
J = arm.jacobian(q)
print(f"N: {N.shape}, |J N| = {np.abs(J @ N).max():.1e}, |NᵀN − I| = {np.abs(N.T @ N - np.eye(2)).max():.1e}, "
      f"|q̇ − (q̇_p + N t)| = {np.abs(res.qdot - res.qdot_particular - N @ res.t).max():.1e}")
assert np.abs(J @ N).max() < 1e-12 and res.task_error < 1e-12
'''),
        _md(r"""
        ## The criterion (6)–(7) against an independent KKT solve

        When J is regular, $\{\dot{\mathbf q}_p + \mathbf N\mathbf t\}$ is exactly the solution set of $\mathbf J\dot{\mathbf q} = \dot{\mathbf x}$,
        so PNS must return the minimiser of

        $$\min_{\dot{\mathbf q}} \tfrac12\|\mathbf B\dot{\mathbf q} - \mathbf z_r\|^2 \ \text{s.t.}\ \mathbf J\dot{\mathbf q} = \dot{\mathbf x},\ \mathbf A\dot{\mathbf q} = \mathbf b,$$

        whose KKT system is
        $\begin{bmatrix}\mathbf B^T\mathbf B & \mathbf J^T & \mathbf A^T\\ \mathbf J & 0 & 0\\ \mathbf A & 0 & 0\end{bmatrix}
        \begin{bmatrix}\dot{\mathbf q}\\ \boldsymbol\lambda\\ \boldsymbol\mu\end{bmatrix} =
        \begin{bmatrix}\mathbf B^T\mathbf z_r\\ \dot{\mathbf x}\\ \mathbf b\end{bmatrix}$.
        We solve it with `numpy.linalg.solve` for a random diagonal B and z_r, first without,
        then with one constraint row (eq. 7) proposed by a small object implementing the
        `Constraint` protocol (here: "TR moves at 0.05 rad/s").
        """),
        _code('''
rng = np.random.default_rng(0)
w = rng.uniform(0.5, 2.0, arm.nq)
z_r = rng.normal(size=arm.nq) * 0.1
B = np.diag(w)


def kkt(J, xdot, A=None, b=None):
    E, e = (J, xdot) if A is None else (np.vstack([J, A]), np.concatenate([xdot, b]))
    K = np.block([[B.T @ B, E.T], [E, np.zeros((len(E), len(E)))]])
    return np.linalg.solve(K, np.concatenate([B.T @ z_r, e]))[: arm.nq]


class TurretSpeed:
    """Constraint protocol: one row q̇_TR = 0.05 rad/s."""
    name = "turret_speed"

    def rows(self, q, qdot_unconstrained):
        A = np.zeros((1, arm.nq)); A[0, 0] = 1.0
        return ConstraintRows(A=A, b=np.array([0.05]), urgency=np.array([1.0]), labels=("TR speed",))


weighted = pnskit.PNS(arm, weights=w)
r0 = weighted.step(q, xdot, z_r=z_r)
r1 = weighted.step(q, xdot, z_r=z_r, constraints=[TurretSpeed()])
A = np.zeros((1, arm.nq)); A[0, 0] = 1.0
e0 = np.abs(r0.qdot - kkt(J, xdot)).max()
e1 = np.abs(r1.qdot - kkt(J, xdot, A, np.array([0.05]))).max()
display(table(["case", "PNS status", "active rows", "max |q̇_PNS − q̇_KKT|", "task error"],
              [("criterion only", r0.qp_status, r0.active_constraints, e0, r0.task_error),
               ("+ one row (eq. 7)", r1.qp_status, r1.active_constraints, e1, r1.task_error)], fmt="{:.2e}"))
assert e0 < 1e-9 and e1 < 1e-9 and abs(r1.qdot[0] - 0.05) < 1e-9
'''),
        _md(r"""
        ## At an exact L2 singularity: PNS vs the plain pseudo-inverse

        On L2 (Fig. 7) the wrist centre C cannot move radially. Command a twist with a component
        along the lost direction $\mathbf u_6$ (the left singular vector of σ_6 = 0). The plain
        pseudo-inverse (`pnskit.PseudoInverse`, reciprocals 1/σ, no truncation) has nothing
        finite to offer; PNS stays bounded by ‖ẋ‖/σ_crit and gives up only the lost component of
        the task (its task error equals that component, up to the σ_crit term).
        """),
        _code('''
U, s, Vt = np.linalg.svd(arm.jacobian(q_L2))
u_lost = U[:, -1]
xdot_s = 0.05 * u_lost + 0.05 * U[:, 0]          # part lost + part in range
print(f"σ at q_L2: {np.array2string(s, precision=3)}; lost direction u6 = {np.array2string(u_lost, precision=3)}")
solvers = {"pinv": pnskit.PseudoInverse(arm), "DLS": pnskit.DampedLeastSquares(arm), "PNS": pnskit.PNS(arm)}
rows = []
with np.errstate(all="ignore"):
    for name, sv in solvers.items():
        r = sv.step(q_L2, xdot_s)
        rows.append((name, float(np.abs(r.qdot).max()), r.task_error))
display(table(["method", "max |q̇| [rad/s]", "‖J q̇ − ẋ‖"], rows, fmt="{:.3g}"))
pns_row = rows[2]
bound = np.linalg.norm(xdot_s) / (1e-3 * s[0])
assert pns_row[1] <= bound and not (rows[0][1] < 1e3)     # pinv unbounded (or inf/nan), PNS bounded
'''),
        _md(r"""
        Approaching the singularity (EL → 0 with SH = UA = 0), the pseudo-inverse speed grows
        like 1/σ_min while PNS saturates at the level set by σ_crit — the "symptomatic treatment"
        of section 4, at the price of a local task error.
        """),
        _code('''
deltas = np.logspace(-7, -0.5, 40)
speeds = {k: [] for k in solvers}
errors = {k: [] for k in solvers}
sig = []
for d in deltas:
    qq = q_L2.copy(); qq[arm.joint_index("EL")] = d
    sig.append(arm.singular_values(qq)[-1])
    for name, sv in solvers.items():
        r = sv.step(qq, xdot_s)
        speeds[name].append(np.abs(r.qdot).max()); errors[name].append(r.task_error)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
for name in solvers:
    axes[0].loglog(deltas, speeds[name], label=name)
    axes[1].loglog(deltas, np.maximum(errors[name], 1e-17), label=name)
axes[0].set_ylabel("max |q̇| [rad/s]"); axes[1].set_ylabel("task error ‖J q̇ − ẋ‖")
for ax in axes:
    ax.set_xlabel("EL [rad] (distance to L2)"); ax.grid(alpha=0.3, which="both"); ax.legend()
show(fig)
print(f"at EL = 1e-7: pinv {speeds['pinv'][0]:.3g} rad/s, PNS {speeds['PNS'][0]:.3g} rad/s")
'''),
        _md(r"""
        ## Joint limits (eq. 8, Figs. 12–13)

        Each range is padded by a safety zone of width w (0.1 here): $q_{i,l} = \text{lower} + w$,
        $q_{i,h} = \text{upper} - w$. A joint needs a constraint when condition (8) holds for its
        **unconstrained** velocity,

        $$\big((\dot q_i < 0)\wedge(q_i < q_{i,l})\big) \vee \big((\dot q_i > 0)\wedge(q_i > q_{i,h})\big),$$

        and then the row $\dot q_i = s_i(q_i)\,\dot q_{i,unc}$ is added (eq. 7). The scaling is
        $s(x) = x(2-x)$ on the normalised distance x to the limit: 1 with zero slope at the zone
        start (continuous acceleration) and 0 at the limit (Fig. 12).
        """),
        _code('''
show(figures.scaling_function(zone=0.1, limit=0.0, path=OUT / "fig12_scaling.png"))
x = np.array([0.0, 0.5, 1.0])
print("s(0), s(0.5), s(1) =", quadratic_scaling(x), "; slope at the zone start:",
      (quadratic_scaling(1.0) - quadratic_scaling(1.0 - 1e-6)) / 1e-6)
'''),
        _code('''
jl = JointLimits(arm, zone=0.1)
i_tl = arm.joint_index("TL")
q_in = arm.random_configuration(4); q_in[i_tl] = arm.lower[i_tl] + 0.03    # TL inside its lower zone
v_unc = np.zeros(arm.nq); v_unc[i_tl] = -0.1                                 # ... and moving down
rows = jl.rows(q_in, v_unc)
print(f"TL range [{arm.lower[i_tl]:.3f}, {arm.upper[i_tl]:.3f}] m, zone starts at {jl.zone_lower[i_tl]:.3f} m")
print("rows:", rows.labels, " A·q̇ ≥", rows.lower, "(no faster toward the limit)  urgency =", rows.urgency)
print("moving up instead →", jl.rows(q_in, -v_unc))
assert abs(rows.lower[0] - quadratic_scaling(0.3) * -0.1) < 1e-15 and rows.upper[0] == np.inf
'''),
        _md(r"""
        ### Fig. 13 from a planner run

        Scenario (c) `joint_limit`: E moves 0.3 m straight down in 4 s while the tower lift TL
        starts at 0.12 m, just above its safety zone. The planner (Fig. 11) runs PNS with the
        joint-limit rows and a posture preference (200 Hz here to keep the notebook short), and
        the plain pseudo-inverse for comparison.
        """),
        _code('''
sc = make_scenario("joint_limit", arm)
logs = {}
for method in ("pinv", "pns"):
    t0 = time.perf_counter()
    logs[method] = Planner(arm, make_solver(method, arm, q_pref=sc.q0), rate=200.0).run(sc.q0, sc.reference)
    print(f"{method}: {time.perf_counter() - t0:.1f} s")
log = logs["pns"]
show(figures.joint_limit_response(log.t, log.q[:, i_tl], log.qdot[:, i_tl], log.qddot[:, i_tl], zone=0.1,
                                  limit=float(arm.lower[i_tl]), joint="TL", unit="m", path=OUT / "fig13_joint_limit.png"))
'''),
        _code('''
rows = []
for method, lg in logs.items():
    sm = lg.summary(arm)
    active = sum("limit:TL" in a for a in lg.active_constraints)
    rows.append((method, lg.q[:, i_tl].min(), arm.lower[i_tl], sm["limit_violations"], active,
                 sm["max_tracking_error"], sm["max_qddot"]))
display(table(["method", "min TL [m]", "TL lower limit [m]", "samples outside limits", "steps with TL row",
               "max tracking error [m]", "max |q̈|"], rows))
assert logs["pns"].q[:, i_tl].min() >= arm.lower[i_tl] and logs["pns"].summary(arm)["limit_violations"] == 0
'''),
    ]


# ===================================================================== 03
def nb03() -> list:
    return [
        _md(r"""
        # 3 · Singularity avoidance with the distance layer

        Section 4 of the paper turns the singularity map into something a local planner can use.
        Every manifold of Table 1 shrinks to a finite set of points in a joint subspace S
        (for L1: S = {SH, UA, EL}); in S the distance to the singularity and its direction are

        $$d := \sqrt{\sum_{i\in S}(q_{i,sing} - q_i)^2} \quad (9), \qquad
        \mathbf d_S := \frac{\mathbf q_{S,sing} - \mathbf q_S}{d},\ \|\mathbf d_S\| = 1 \quad (10).$$

        Two ways to use them: a **virtual force** $\mathbf f_S = f(d)\,\mathbf d_S$ applied through the
        criterion's motion preference $\mathbf z_r$ (eq. 6), or a **safety sphere**: when

        $$(d < d_{safe}) \wedge (\mathbf d_S^T\dot{\mathbf q}_S > 0) \quad (11)$$

        one constraint row decelerates the radial motion to a stop before $d_{circ}$.
        The paper's first option, *virtual joint limits*, appears at the end.
        """),
        _code(COMMON + '''
from pnskit.avoidance import (RepulsiveForce, SafetySphere, SingularityDistance, radial_scaling, repulsion,
                              singularity_avoidance, virtual_joint_limits)
from pnskit.planner import Planner
from pnskit.scenarios import make_scenario, make_solver
from pnskit.singularity import classify, relative_sigma_min

arm = pnskit.load_arm()
'''),
        _md(r"""
        ## Distances over the whole map (eqs. 9–10)

        `SingularityDistance()` covers the complete map (Table 1 + W0, W90, WE0, WEπ of
        notebook 1). Angle differences are wrapped; d_S is returned in full-q coordinates (zero
        outside S). The start of scenario (a) lies 0.35 rad from L2:
        """),
        _code('''
sd = SingularityDistance()
sc = make_scenario("line_through_L2", arm)
q0 = sc.q0
print("map:", ", ".join(sd.names))
near = sd.per_manifold(q0)[:5]
table(["manifold", "d [rad]", "branch", "d_S (non-zero entries)"],
      [(n.name, n.distance, n.branch, ", ".join(f"{j}:{v:+.3f}" for j, v in zip(arm.joint_names, n.direction) if abs(v) > 1e-12))
       for n in near])
'''),
        _md(r"""
        Independent checks: the foot point $\mathbf q + d\,\mathbf d_S$ lies on the manifold
        (`classify`) and is numerically singular (SVD); and the gradient of d is $-\mathbf d_S$
        (central differences).
        """),
        _code('''
name, d, dS = sd(q0)
q_foot = q0 + d * dS
h = 1e-6
grad = np.array([(sd(q0 + h * e)[1] - sd(q0 - h * e)[1]) / (2 * h) for e in np.eye(arm.nq)])
print(f"nearest: {name}, d = {d:.4f} rad; foot point on {classify(q_foot)}, "
      f"σ_min/σ_max there = {relative_sigma_min(arm, q_foot)[0]:.1e}; |∇d + d_S| = {np.abs(grad + dS).max():.1e}")
assert name in classify(q_foot) and relative_sigma_min(arm, q_foot)[0] < 1e-9 and np.abs(grad + dS).max() < 1e-6
'''),
        _md(r"""
        ## Force profile and sphere scaling

        * repulsion $f(d) = k\,(1 - d/d_{safe})^2$ for $d < d_{safe}$ (C¹ at $d_{safe}$), applied as the
          joint-velocity preference $-\sum f(d)\,\mathbf d_S$ (it points *away* from the singularity);
        * sphere row $\mathbf d_S^T\dot{\mathbf q} = s(d)\,\mathbf d_S^T\dot{\mathbf q}_{unc}$ with the Fig. 12 quadratic
          $s = x(2-x)$, $x = (d - d_{circ})/(d_{safe} - d_{circ})$: 1 at $d_{safe}$, 0 at $d_{circ}$.

        Defaults: $d_{safe} = 0.3$ rad, $d_{circ} = 0.1$ rad, $k = 0.5$ rad/s.
        """),
        _code('''
dd = np.linspace(0, 0.4, 400)
fig, ax = plt.subplots(figsize=(6, 3.2))
ax.plot(dd, repulsion(dd, 0.3, 0.5) / 0.5, label="f(d)/k (force)")
ax.plot(dd, radial_scaling(dd, 0.3, 0.1), label="s(d) (sphere row)")
for x, lab in ((0.1, "d_circ"), (0.3, "d_safe")):
    ax.axvline(x, color="k", lw=0.8, ls="--"); ax.text(x, 1.02, lab, ha="center")
ax.set_xlabel("d [rad]"); ax.grid(alpha=0.3); ax.legend()
show(fig)
'''),
        _md(r"""
        At a configuration 0.2 rad from L2 (inside the zone): the force's preference raises d at
        the rate f(d) to first order, and the sphere emits a row only while the unconstrained
        motion approaches (condition 11).
        """),
        _code('''
q_sing = sc.singular_configuration
q_in = q_sing.copy()
q_in[[arm.joint_index(j) for j in ("SH", "UA", "EL")]] = 0.2 / math.sqrt(3)
force = RepulsiveForce(sd, d_safe=0.3, gain=0.5)
sphere = SafetySphere(sd, d_safe=0.3, d_circ=0.1)
name, d_in, dS_in = sd(q_in)
v, active, _ = force.explain(q_in)
rate = (sd(q_in + 1e-6 * v)[1] - sd(q_in - 1e-6 * v)[1]) / 2e-6
print(f"{name}: d = {d_in:.3f}; force preference {np.array2string(v, precision=3)} (active on {active})")
print(f"dd/dt along it = {rate:.4f} rad/s, f(d) = {force.magnitude(d_in):.4f} rad/s")
approach = sphere.rows(q_in, 0.2 * dS_in)
print("approaching: rows", approach.labels, "A =", np.array2string(approach.A[0], precision=3), "A·q̇ ≤", approach.upper)
print("leaving:    ", sphere.rows(q_in, -0.2 * dS_in))
assert abs(rate - force.magnitude(d_in)) < 1e-6 and sphere.rows(q_in, -0.2 * dS_in) is None
prefs, cons = singularity_avoidance(arm, mode="both")
print("singularity_avoidance(arm) →", prefs, cons)
'''),
        _md(r"""
        ## Scenario (a)/(d): a straight line whose pseudo-inverse solution crosses L2

        E moves along +y at 0.1 m/s for 4 s at constant orientation. The start was built by
        integrating the pseudo-inverse *backwards* from the L2 configuration of Fig. 7, so the
        pseudo-inverse reaches L2 at t = 2 s. Four methods through the planner (Fig. 11), at
        250 Hz to keep the notebook short (the docs' table uses 1 kHz):

        * `pinv` — plain pseudo-inverse;
        * `pns` — PNS with joint limits and the posture preference (handling, eqs. 12–13);
        * `pns+force` — plus the repulsive force (eqs. 9–10 in z_r);
        * `pns+sphere` — plus the safety-sphere rows (eq. 11).
        """),
        _code('''
logs, times = {}, {}
for method in ("pinv", "pns", "pns+force", "pns+sphere"):
    t0 = time.perf_counter()
    logs[method] = Planner(arm, make_solver(method, arm, q_pref=sc.q0), rate=250.0).run(sc.q0, sc.reference)
    times[method] = time.perf_counter() - t0
assert np.allclose(make_scenario("avoid_L2", arm).q0, sc.q0)   # scenario (d) = path (a), with avoidance
print(sc.description)
print(", ".join(f"{k}: {v:.1f} s" for k, v in times.items()))
'''),
        _code('''
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
for method, lg in logs.items():
    axes[0].plot(lg.t, lg.distance, label=method)
    axes[1].semilogy(lg.t, lg.sigma_ratio, label=method)
axes[0].axhline(0.3, color="k", ls="--", lw=0.8); axes[0].axhline(0.1, color="k", ls=":", lw=0.8)
axes[0].set_ylabel("d to the nearest manifold [rad]"); axes[1].set_ylabel("σ_min/σ_max")
for ax in axes:
    ax.set_xlabel("t [s]"); ax.grid(alpha=0.3, which="both"); ax.legend(fontsize=8)
show(fig)
'''),
        _code('''
show(figures.singular_values_along(logs, title=sc.description, path=OUT / "singular_values_line_through_L2.png"))
'''),
        _md(r"""
        ## The comparison table (`Log.summary`)

        The pseudo-inverse runs into L2 (d → 0) with a spike in q̈; PNS's handling bounds the
        speeds but costs task accuracy near the singularity; the force and the sphere keep the
        arm away from L2 (the sphere guarantees d ≥ d_circ up to discretisation) while tracking
        the line exactly, because they act only in the null space.

        The PNS methods run inside the *envelope* (speed, acceleration and position limits,
        on by default in the planner): the constant-speed line starts at full speed from rest,
        so the task is time-scaled at first (`time_scaled`) and the reference waits for the
        arm (`delay`); the path itself is kept exactly. The line also stops dead at its end,
        which no arm with finite acceleration can follow, so the task error is measured along
        the path (reference time τ < duration).
        """),
        _code('''
keys = ["min_distance", "min_sigma_ratio", "max_task_error", "max_tracking_error", "max_qddot", "max_qdot_over_limit",
        "max_qddot_over_limit", "envelope_violations", "time_scaled", "delay", "limit_violations"]
summary = {m: lg.summary(arm) for m, lg in logs.items()}
on_path = {m: lg.reference_time < sc.duration - 1e-9 for m, lg in logs.items()}
for m, lg in logs.items():
    summary[m]["max_task_error"] = float(lg.task_error[on_path[m]].max())
display(table(["method"] + keys, [(m, *(s[k] for k in keys)) for m, s in summary.items()], fmt="{:.3g}"))
nearest = {m: sorted(set(map(str, lg.nearest_manifold[lg.distance < 0.3]))) for m, lg in logs.items()}
print("manifolds within d_safe along the runs:", nearest)
assert summary["pinv"]["min_distance"] < 0.01
assert summary["pns+sphere"]["min_distance"] > 0.09 and summary["pns+force"]["min_distance"] > 0.05
assert max(summary[m]["max_task_error"] for m in ("pns+force", "pns+sphere")) < 1e-6
assert all(summary[m]["envelope_violations"] == 0 for m in ("pns", "pns+force", "pns+sphere"))
'''),
        _md(r"""
        ## From the home pose: the paper's method against the envelope

        The home pose (revolute joints at 0, TL = 0.3 m) lies on L2, A1, A5, W0 and WE0 at once.
        Asked to move E at 5 cm/s from there, the paper's method as published (`PNS.paper`:
        eq. 13 bounds ‖q̇‖ by 2‖ẋ‖/σ_crit, a mathematical bound) and the default solver
        (the same method inside the envelope, priorities envelope > safety rows > the
        time-scaled task):
        """),
        _code('''
from pnskit.planner import StraightLine

home = np.zeros(8); home[1] = 0.3
line = StraightLine(duration=2.0, start=arm.placement(home), end=arm.position(home) + [0.1, 0.0, 0.0],
                    gain=10.0, profile="constant")
home_logs = {"PNS.paper + avoidance": Planner(arm, pnskit.PNS.paper(arm, avoid_singularities=True)).run(home, line),
             "PNS + avoidance (default envelope)": Planner(arm, pnskit.PNS(arm, avoid_singularities=True)).run(home, line)}
hk = ["max_qdot_over_limit", "max_qddot_over_limit", "envelope_violations", "min_task_scale", "time_scaled", "delay",
      "max_tracking_error"]
hs = {m: lg.summary(arm) for m, lg in home_logs.items()}
display(table(["solver"] + hk, [(m, *(s[k] for k in hk)) for m, s in hs.items()], fmt="{:.3g}"))
assert hs["PNS.paper + avoidance"]["max_qdot_over_limit"] > 1.5
assert hs["PNS + avoidance (default envelope)"]["envelope_violations"] == 0
'''),
        _md(r"""
        ## The paper's first option: virtual joint limits

        `virtual_joint_limits(arm, q0, ["L2"])` cuts one joint pinned in every branch of L2 to the
        arc around q0 free of its singular values (minus a margin); the box is then guarded by the
        ordinary joint-limit rows of eq. (8).
        """),
        _code('''
vl = virtual_joint_limits(arm, sc.q0, ["L2"])
print("cuts:", vl.cuts)
solver = pnskit.PNS(arm, constraints=[pnskit.JointLimits(arm, zone=0.1), vl.constraint(arm, zone=0.1)],
                    preferences=[pnskit.ConfigurationControl(arm, q_pref=sc.q0, gain=0.2)])
log_vl = Planner(arm, solver, rate=250.0).run(sc.q0, sc.reference)
s_vl = log_vl.summary(arm)
display(table(["method"] + keys, [("pns + virtual limits", *(s_vl[k] for k in keys))], fmt="{:.3g}"))
assert s_vl["min_distance"] > 0.05
'''),
        _md(r"""
        ## Optional: replay in meshcat

        The PNS + sphere run as a standalone HTML replay (meshcat's animation controls, the
        path of E, the manipulability ellipsoid, the marker coloured by the distance d).
        """),
        _code('''
from pnskit.viewer import ArmViewer

viewer = ArmViewer(arm, serve=False)
viewer.replay(logs["pns+sphere"], max_frames=120)
html = viewer.export_html(OUT / "replay_line_through_L2.html", title="pnskit: PNS + sphere")
print(f"wrote {html} ({html.stat().st_size / 1e6:.1f} MB)")
IFrame(str(html), width=900, height=500)
'''),
    ]


# ===================================================================== 04
def nb04() -> list:
    return [
        _md(r"""
        # 4 · Mapping other robots

        Table 1 was derived by hand for one arm. `pnskit.singularity.discover` produces a
        Table-1-like description for **any** serial arm from numerical evidence:

        1. a random-start search pushes configurations onto the singular set {rank J < 6}
           (eqs. 2–3; smooth residual ‖Jᵀu‖² + (uᵀu − 1)², trust-region least squares);
        2. at each member, the tangent space of the singular set (the derivative of the rank
           condition, uᵀ(∂J/∂q·δq)W = 0) gives the family's dimension and each joint's role —
           **free**, **pinned**, or **related**;
        3. members are grouped into branches by their pinned values, and the related joints are
           fitted by a linear relation mod π (like A5's UA ± LA) or a trigonometric one
           (null vector of a product-Fourier feature matrix).

        A family is only as complete as the search that fed it; the number of starts is kept
        small here so the notebook runs in seconds.
        """),
        _code(COMMON + '''
from pnskit.robots import load_robot
from pnskit.singularity import discover, relative_min_singular_values

ur5 = load_robot("ur5")
panda = load_robot("panda")
for robot in (ur5, panda):
    print(robot.model.name, robot.nq, "joints, end frame", robot.end_frame, ":", ", ".join(robot.joint_names))
'''),
        _md(r"""
        ## UR5

        A 6-DOF arm: singular configurations have a 5-dimensional family structure
        (codimension 1 of a square J). 150 random starts (the trigonometric fit of a relation among three
        joints needs ≥ 30 members of the family):
        """),
        _code('''
t0 = time.perf_counter()
fams = discover(ur5, frame="tool0", starts=150, seed=0)
print(f"discover: {time.perf_counter() - t0:.1f} s")
for f in fams:
    print(f.describe(), "\\n")
'''),
        _md(r"""
        ### Against UR5's known analytic conditions

        For the UR5 (DH lengths a2, a3 and wrist offset d5), det J factors into

        * **shoulder**: $a_2\cos q_2 + a_3\cos(q_2+q_3) - d_5\sin(q_2+q_3+q_4) = 0$ (wrist centre on the axis of joint 1),
        * **elbow**: $\sin q_3 = 0$ (arm stretched or folded),
        * **wrist**: $\sin q_5 = 0$ (joints 4 and 6 parallel).

        The lengths are read from the model's joint placements. Every member of each discovered
        family must satisfy exactly one of them, and the fitted shoulder relation, normalised by
        a2, must have the coefficients of the expansion of the analytic one.
        """),
        _code('''
import re

place = {ur5.model.names[i]: np.array(ur5.model.jointPlacements[i].translation) for i in range(1, ur5.model.njoints)}
a2, a3, d5 = place["elbow_joint"][2], place["wrist_1_joint"][2], place["wrist_3_joint"][2]
print(f"a2 = {a2:.5f} m, a3 = {a3:.5f} m, d5 = {d5:.5f} m  →  a3/a2 = {a3 / a2:.6f}, d5/a2 = {d5 / a2:.6f}")


def conditions(Q):
    q2, q3, q4, q5 = Q[:, 1], Q[:, 2], Q[:, 3], Q[:, 4]
    return {"shoulder": np.abs(a2 * np.cos(q2) + a3 * np.cos(q2 + q3) - d5 * np.sin(q2 + q3 + q4)),
            "elbow": np.abs(np.sin(q3)), "wrist": np.abs(np.sin(q5))}


rows = []
for f in fams:
    c = conditions(f.members)
    ratio = relative_min_singular_values(ur5, f.members, "tool0").max()
    rows.append((f.name, f.count, ", ".join(f.pinned) or "-", ", ".join(f.related) or "-",
                 *(c[k].max() for k in ("shoulder", "elbow", "wrist")), ratio))
    assert min(c[k].max() for k in c) < 1e-7
table(["family", "members", "pinned", "related", "max shoulder", "max |sin q3|", "max |sin q5|", "worst σ_min/σ_max"],
      rows, fmt="{:.1e}")
'''),
        _code('''
shoulder = next(f for f in fams if not f.pinned)
text = shoulder.relations[0]
fitted = {}
for coef, body in re.findall(r"([+-][0-9.e+-]+)·([^+-]+?)(?= [+-]| =)", text):
    fitted[tuple(sorted(body.replace("_joint", "").split("·")))] = float(coef)
# cos q2 + (a3/a2) cos(q2+q3) − (d5/a2) sin(q2+q3+q4), expanded in products of cos/sin:
k3, k5 = a3 / a2, d5 / a2
expected = {("cos shoulder_lift",): 1.0,
            ("cos elbow", "cos shoulder_lift"): k3, ("sin elbow", "sin shoulder_lift"): -k3,
            ("cos elbow", "cos wrist_1", "sin shoulder_lift"): -k5, ("cos shoulder_lift", "cos wrist_1", "sin elbow"): -k5,
            ("cos elbow", "cos shoulder_lift", "sin wrist_1"): -k5, ("sin elbow", "sin shoulder_lift", "sin wrist_1"): k5}
display(table(["term", "fitted", "analytic"], [("·".join(k), fitted.get(k, 0.0), v) for k, v in expected.items()], fmt="{:.6f}"))
assert set(fitted) == set(expected) and max(abs(fitted[k] - expected[k]) for k in expected) < 1e-5
'''),
        _md(r"""
        ## Panda

        A 7-DOF arm: one redundant DOF, a 6×7 Jacobian, and singular families of dimension 5
        (codimension 2). There is no published closed form to compare with; the families are
        described from the members found (40 starts), and every member is checked by the SVD.
        With so few members per family the relations among the related joints cannot be fitted
        yet (more starts, e.g. `pnskit map --search`, fill them in); for the same reason the
        joint5 = +π/2 and −π/2 branches are still listed as separate families.
        """),
        _code('''
t0 = time.perf_counter()
pfams = discover(panda, frame=panda.end_frame, starts=40, seed=0)
print(f"discover: {time.perf_counter() - t0:.1f} s")
for f in pfams:
    print(f.describe(), "\\n")
worst = max(relative_min_singular_values(panda, f.members, panda.end_frame).max() for f in pfams)
print(f"worst σ_min/σ_max over all members: {worst:.1e}")
assert worst <= 1e-8
assert all(f.dimension == 5 for f in pfams if not f.relations or not f.relations[0].startswith("corank"))
'''),
        _md(r"""
        ## The singular map of any arm: `map_arm`

        `discover` describes what the members show; `map_arm` turns that into a **map** a
        planner can use. Every family carries

        * its **pinned** joints and values (branches that differ only by v ↦ −v, v + π, π − v merge),
        * the **remaining condition** on its related joints — a validated closed form where one
          fits, otherwise the rank condition itself, σ_min(J) = 0 at the pinned values, and the
          joint-role patterns of the tangent analysis (so that another family crossing the slice
          is not counted),
        * a **distance** (pins snapped, Gauss–Newton onto the condition, tangent corrections to the
          nearest point) with its direction d_S = −∇d.

        Every fifth start of the search is held out; the map reports the fraction of those
        singular configurations it classifies. Small searches here, so that the notebook runs fast.
        """),
        _code('''
from pnskit.singularity import map_arm

xarm7 = load_robot("xarm7")
maps = {}
for name, robot, starts in (("ur5", ur5, 150), ("panda", panda, 300), ("xarm7", xarm7, 300)):
    t0 = time.perf_counter()
    print(f"mapping {name} ({starts} starts) …", flush=True)   # progress: one line per search round
    maps[name] = map_arm(robot, starts=starts, max_rounds=1, seed=0,
                         progress=lambda line: print(f"  {name}: {line}", flush=True))
    print(maps[name].describe(), f"\\n(map_arm: {time.perf_counter() - t0:.1f} s)\\n", flush=True)
'''),
        _md(r"""
        ### Checked against evidence the mapper never saw

        An independent singular set: random starts driven to σ_min = 0 by `scipy.optimize.least_squares`
        on r(q) = J(q)ᵀu(q) (u the left singular vector of σ_min, so ‖r‖ = σ_min), other seeds. The
        map must classify (almost) all of it, and (almost) none of uniform random configurations.
        """),
        _code('''
from scipy.optimize import least_squares


def independent(robot, n, seed=12345):
    fid = robot.frame_id(robot.end_frame)
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        last = {"u": None}

        def r(q):
            J = robot.frame_jacobian(q, fid)
            U, S, _ = np.linalg.svd(J)
            u = U[:, -1] if last["u"] is None or U[:, -1] @ last["u"] >= 0 else -U[:, -1]
            last["u"] = u
            return J.T @ u / S[0]

        x = least_squares(r, rng.uniform(-np.pi, np.pi, robot.nq), method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15).x
        s = np.linalg.svd(robot.frame_jacobian(x, fid), compute_uv=False)
        if s[-1] / s[0] <= 1e-11:
            out.append(x)
    return np.array(out)


rows = []
for name, robot in (("ur5", ur5), ("panda", panda), ("xarm7", xarm7)):
    m = maps[name]
    S = independent(robot, 40)
    U = np.random.default_rng(99).uniform(-np.pi, np.pi, size=(300, robot.nq))
    rows.append((name, len(m.families), sum(f.count for f in m.families), f"{m.meta['coverage']:.0%}",
                 f"{m.on_map(S).mean():.0%}", f"{m.on_map(U).mean():.1%}"))
display(table(["arm", "families", "members", "held-out coverage", "independent singular set", "uniform random"], rows))
assert all(float(r[4][:-1]) >= 97 and float(r[5][:-1]) <= 1 for r in rows)
'''),
        _md(r"""
        ### Avoidance with the map: Panda and xArm7

        `PNS(arm, avoid_singularities=True)` uses the arm's map (computed on first use and cached on
        disk, or passed as `manifolds=`) for the repulsive force and the safety spheres, as it uses
        the complete map on the RTR⁶ arm, and adds the conditioning guard. A task that walks the
        pseudo-inverse into the map: a uniform configuration inside the joint limits is moved onto
        its nearest point q_s of the map, and E follows the motion of the straight joint path
        q_s ∓ 0.4 rad along the map's normal there (the construction of `tests/test_map_avoidance.py`).

        In a control loop the envelope (speed, acceleration, position limits) outranks the sphere.
        The paper's row (eq. 11) slows the radial approach by a profile of d alone, so an approach
        that is too fast to be braked at the acceleration limits passes d_circ. On these arms the
        sphere is therefore **braking-aware** by default: the radial speed toward each family within
        d_safe is bounded by the stricter of the paper's profile and the speed from which the arm can
        still stop before d_circ, √(2a(d − d_circ)) with a the radial deceleration the joint
        acceleration limits allow (half of it granted), as one inequality per family. On top of that
        every joint of the map is capped at V(d)/√n, V(d) = max(0.2 rad/s, √(2a(d − d_circ))). The
        map's distance is to a *locally* nearest point, and the cap guards the places where another part
        of the singular set becomes the nearest one and a fast slide turns into a fast approach in one step.
        Both runs below go through the `Planner` with the default envelope. The oracle is the map's
        distance evaluated cold on every logged configuration, and numpy's SVD of pinocchio's Jacobian.
        """),
        _code('''
import pinocchio as pin
from pnskit.avoidance import DEFAULT_D_CIRC, DEFAULT_D_SAFE
from pnskit.planner import JointPath, Planner


def approach_task(robot, m, seed, half=0.4, margin=0.05, dt=2e-3):
    """The first seeded task on which the pseudo-inverse walks into the map (cold d ≤ 0.01 rad)."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.lower + half + margin, robot.upper - half - margin
    while True:
        q_r = rng.uniform(lo, hi)
        _, d, D = m.distance(q_r)
        if not (np.isfinite(d) and 0.02 < d < 1.0):
            continue
        q_s = q_r + d * D                       # on the map; D is its normal there
        q0, q1 = q_s - half * D, q_s + half * D
        if np.any(np.minimum(q0, q1) < robot.lower + margin) or np.any(np.maximum(q0, q1) > robot.upper - margin):
            continue
        if m.distance_batch(q0[None])[1][0] < DEFAULT_D_SAFE:
            continue
        ref = JointPath(duration=1.0, gain=50.0, arm=robot, q_start=q0, q_end=q1)
        pinv, q, Q = pnskit.PseudoInverse(robot, frame=m.frame), q0.copy(), []
        for k in range(int(round(ref.duration / dt)) + 1):   # the pseudo-inverse: bare steps, no envelope
            M = robot.placement(q, m.frame)
            q = q + dt * pinv.step(q, ref.command_at(k * dt, M.translation, M.rotation)[0]).qdot
            Q.append(q.copy())
        if m.distance_batch(np.array(Q)[::2])[1].min() <= 0.01:
            return ref, q0, np.array(Q)


def oracle(robot, m, Q):
    data, fid = robot.model.createData(), robot.model.getFrameId(m.frame)
    r = [np.linalg.svd(pin.computeFrameJacobian(robot.model, data, q, fid, pin.LOCAL_WORLD_ALIGNED),
                       compute_uv=False) for q in Q]
    return m.distance_batch(Q)[1], np.array([s[-1] / s[0] for s in r])
'''),
        _code('''
fig, axes = plt.subplots(1, 2, figsize=(10, 3.2), sharey=True)
rows = []
for ax, name, robot in zip(axes, ("panda", "xarm7"), (panda, xarm7)):
    m = maps[name]
    t0 = time.perf_counter()
    ref, q0, Q_pinv = approach_task(robot, m, seed=1)
    print(f"{name}: task found, pseudo-inverse run ({time.perf_counter() - t0:.1f} s)", flush=True)
    runs = {"pseudo-inverse (no envelope)": Q_pinv}
    for label, opts in (("PNS + paper's sphere row", {"manifolds": m, "braking": None}),
                        ("PNS + braking-aware sphere (default)", {"manifolds": m})):
        t0 = time.perf_counter()
        log = Planner(robot, pnskit.PNS(robot, avoid_singularities=True, avoidance_options=opts), rate=500.0,
                      monitor=None).run(q0, ref)
        runs[label] = log.q
        runs[label + " τ"] = log.reference_time[-1]
        print(f"{name}: {label}: {len(log.t)} steps in {time.perf_counter() - t0:.1f} s", flush=True)
    for label in [k for k in runs if not k.endswith(" τ")]:
        d, r = oracle(robot, m, runs[label])
        t = np.arange(len(d)) * 2e-3
        ax.plot(t, d, label=label)
        rows.append((name, label, d.min(), r.min(), runs.get(label + " τ", 1.0)))
    ax.axhline(DEFAULT_D_CIRC, ls="--", c="k", lw=0.8)
    ax.axhline(0.9 * DEFAULT_D_CIRC, ls=":", c="r", lw=0.8)
    ax.set_title(name); ax.set_xlabel("t [s]"); ax.grid(alpha=0.3)
axes[0].set_ylabel("distance to the map [rad]"); axes[1].legend(fontsize=7)
show(fig)
display(table(["arm", "method", "min d [rad]", "min σ_min/σ_max", "τ reached [s] of 1.0"], rows, fmt="{:.3g}"))
for name, label, d_min, r_min, _ in rows:
    if label.startswith("pseudo"):
        assert d_min <= 0.01
    if "braking" in label:
        assert d_min >= 0.9 * DEFAULT_D_CIRC and r_min >= 1e-3
'''),
        _md(r"""
        The path of these tasks leads through a singular configuration, and with one redundant DOF
        there is often no way around it: the braking-aware sphere then stops the arm in front of the
        map (the task is time-scaled, s → 0, and the run ends with τ < 1 after the planner's
        `max_delay`), where the paper's row, outranked by the envelope, lets it pass d_circ.
        `tests/test_map_avoidance.py` asserts d ≥ 0.9 d_circ and σ_min/σ_max ≥ 10⁻³ on four tasks per arm.
        """),
        _md(r"""
        ## The manipulability gradient (the option without a map)

        The gradient of log det(JJᵀ) (eq. 3; ∂J/∂q from Pinocchio's analytic kinematic Hessian)
        stays available as a joint-velocity preference, active when σ_min < σ_safe and projected
        by PNS into the null space. With the hand commanded to stay still (ẋ = 0), the
        one-dimensional self-motion climbs away from the singularity while the hand does not move.
        """),
        _code('''
from pnskit.avoidance import ManipulabilityGradient

q_p = np.array([-0.95, -1.3, 2.06, -0.41, 1.54, 2.56, 0.16])       # σ_min ≈ 6e-4
runs = {"PNS, no preference": pnskit.PNS(panda, frame=panda.end_frame),
        "PNS + manipulability gradient": pnskit.PNS(panda, frame=panda.end_frame,
                                                    preferences=[ManipulabilityGradient(panda, sigma_safe=0.1, gain=0.5)])}
dt, steps = 2e-3, 500
fig, ax = plt.subplots(figsize=(6, 3.2))
rows = []
for label, solver in runs.items():
    q = q_p.copy(); M0 = panda.placement(q); sig = [panda.singular_values(q)[-1]]
    for _ in range(steps):
        q = q + dt * solver.step(q, np.zeros(6)).qdot
        sig.append(panda.singular_values(q)[-1])
    drift = np.linalg.norm(panda.placement(q).translation - M0.translation)
    rows.append((label, sig[0], sig[-1], drift))
    ax.plot(np.arange(steps + 1) * dt, sig, label=label)
ax.set_xlabel("t [s]"); ax.set_ylabel("σ_min of J"); ax.grid(alpha=0.3); ax.legend()
show(fig)
display(table(["run", "σ_min start", "σ_min end", "hand drift [m]"], rows, fmt="{:.2e}"))
assert rows[1][2] > 1.5 * rows[1][1] and rows[1][3] < 1e-5
'''),
    ]

# ===================================================================== 05
def nb05() -> list:
    return [
        _md(r"""
        # 5 · Planning on the map

        Section 4 of the paper names two uses of the singularity map. Notebook 3 showed the local
        one (virtual forces, safety spheres). This is the other: *"if a global planning approach is
        taken, singularity manifolds are present as virtual obstacles constraining the configuration
        space and a suitable planner can guide the robot around them."*

        `pnskit.plan` (extra `pnskit[plan]`: OMPL and TOPP-RA) plans

        * `plan_path(arm, q0, path)` — E along a Cartesian path, the redundancy chosen over the whole
          path (dynamic programming over self-motion samples at stations), conditioned
          (σ_min/σ_max ≥ 5·10⁻³), collision-free, inside the limits, then time-optimal (TOPP-RA);
        * `plan_motion(arm, q_start, q_goal, obstacles)` — a joint-space motion (OMPL RRTConnect)
          around obstacles and the map, then TOPP-RA.
        """),
        _code(COMMON + '''
from pnskit.planner import Planner
from pnskit.plan import Obstacle, plan_motion, plan_path
from pnskit.plan.tasks import crossing_pairs, load_walking_tasks, pseudo_inverse_walk
from pnskit.viewer import ArmViewer, sigma_ratio, show_plan

arm = pnskit.load_arm()
'''),
        _md(r"""
        ## A path the local planner cannot keep

        A stored *walking task*: E moves along a straight line at constant twist for 3 s. The
        pseudo-inverse (resolved rate, feedback 50/s) walks into the map on it. PNS with the
        singularity avoidance, which sees only the present, is pushed off some of these lines by more
        than a millimetre (the table of `benchmarks/bench_planning.py` in the README; `make demo` runs
        this one); near the wrist families its 3 s run also costs several seconds of computation, so
        it is not repeated here.
        """),
        _code('''
task = load_walking_tasks()[2]
line = task.reference(arm)
walk = pseudo_inverse_walk(arm, line, task.q0)
print(f"pseudo-inverse: min σ_min/σ_max = {sigma_ratio(arm, walk[::5]).min():.1e} (near {task.manifold})")
'''),
        _md(r"""
        ## Planned with look-ahead

        `plan_path` returns a `Trajectory` sampled at 1 kHz, with the planned `fraction` of the path
        (1 here) and, below 1, the `reason`. Every sample is checked: E on the path (≤ 0.1 mm,
        ≤ 1 mrad), σ ratio ≥ 5·10⁻³, no collision, speed and acceleration limits by finite differences.
        """),
        _code('''
t0 = time.perf_counter()
plan = plan_path(arm, task.q0, line)
print(plan, f"planned in {time.perf_counter() - t0:.2f} s")
i = plan.info
table(["fraction", "duration [s]", "min σ ratio", "max E error [mm]", "max θ error [mrad]", "max |q̇|/v", "max |q̈|/a"],
      [(plan.fraction, plan.duration, i["min_ratio"], 1e3 * i["max_position_error"],
        1e3 * i["max_orientation_error"], i["speed_ratio"], i["acceleration_ratio"])])
'''),
        _md(r"""
        ## … and around an obstacle

        A ball where the planned elbow passes (clear of E's path). The plan changes the redundancy
        to pass it, still on the path and off the map.
        """),
        _code('''
elbow = np.array([arm.position(q, "B") for q in plan.q])
ball = Obstacle.sphere(0.03, elbow[int(np.argmax(np.linalg.norm(elbow - elbow[0], axis=1)))], name="ball")
around = plan_path(arm, task.q0, line, [ball])
print(around, around.reason or "")
print(f"min σ ratio {around.info['min_ratio']:.3f}, max E error {1e3 * around.info['max_position_error']:.4f} mm")
'''),
        _md(r"""
        ## Tracking the plan with PNS, executing it in MuJoCo

        A `Trajectory` is a `Reference`: the `Planner` tracks E with task feedback, and passes the
        plan's joint velocity (plus a joint feedback) to PNS as the null-space preference z_r of
        criterion (6), so the redundancy follows the plan. `execute(plant)` sends the samples to a
        plant as set-points.
        """),
        _code('''
tracked = Planner(arm, pnskit.PNS(arm), monitor=None).run(task.q0, around)
s = tracked.summary(arm)
print(f"PNS tracking the plan: max tracking error {1e3 * s['max_tracking_error']:.4f} mm, "
      f"min σ ratio {s['min_sigma_ratio']:.3f}, envelope violations {s['envelope_violations']}")
try:
    from pnskit.sim import MujocoPlant
except ImportError as exc:
    print("MuJoCo not installed:", exc)
else:
    run = around.execute(MujocoPlant(arm))
    print(f"MuJoCo: max |q - q_plan| = {run['error'].max():.1e} rad")
'''),
        _code('''
fig, ax = plt.subplots(figsize=(7, 3))
ax.semilogy(np.arange(len(walk)) / 500.0, sigma_ratio(arm, walk), label="pseudo-inverse on the line")
ax.semilogy(around.t, sigma_ratio(arm, around.q), label="plan_path (around the ball)")
ax.axhline(5e-3, color="k", ls=":", lw=0.8)
ax.set_xlabel("t [s]"); ax.set_ylabel("σ_min/σ_max"); ax.legend(); ax.grid(True, alpha=0.3)
show(fig)
'''),
        _code('''
viewer = ArmViewer(arm, serve=False)
show_plan(viewer, around)
html = viewer.export_html(OUT / "plan_around_the_ball.html", title="pnskit: plan_path around a ball")
IFrame(str(html), width=900, height=500)
'''),
        _md(r"""
        ## A joint-space motion around the map

        The straight joint line between these two configurations passes through a manifold of
        Table 1; `plan_motion` goes around it (σ_min/σ_max ≥ 5·10⁻³ all along), time-optimally.
        """),
        _code('''
qa, qb = crossing_pairs(arm, 1, seed=17)[0]
direct = qa + np.linspace(0, 1, 400)[:, None] * (qb - qa)
motion = plan_motion(arm, qa, qb, seed=0)
print(f"straight line: min σ ratio {sigma_ratio(arm, direct).min():.1e}; "
      f"planned: {motion}, min σ ratio {motion.info['min_ratio']:.3f}, "
      f"{motion.info['waypoints']} waypoints, planned in {motion.info['planning_time']:.2f} s")
'''),
    ]


NOTEBOOKS = {
    "01_arm_and_singularity_map.ipynb": nb01,
    "02_pns_detection_handling.ipynb": nb02,
    "03_avoidance.ipynb": nb03,
    "04_other_robots.ipynb": nb04,
    "05_planning_on_the_map.ipynb": nb05,
}


def build(name: str) -> str:
    cells = NOTEBOOKS[name]()
    stem = name.split("_")[0]
    for i, c in enumerate(cells):
        c["id"] = f"nb{stem}-{i:02d}"
    nb = notebook(cells)
    nbformat.validate(nb)
    return nbformat.writes(nb) + "\n"


def main(argv: list[str]) -> int:
    check = "--check" in argv
    stale = []
    for name in NOTEBOOKS:
        text = build(name)
        path = HERE / name
        if check:
            if not path.is_file() or path.read_text(encoding="utf-8") != text:
                stale.append(name)
        else:
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path}")
    if stale:
        print("out of date (run notebooks/build_notebooks.py):", ", ".join(stale))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
