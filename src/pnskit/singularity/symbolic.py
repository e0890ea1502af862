"""Symbolic derivation of the wrist families (sympy): where Table 1 is incomplete.

With WT ∈ {0, ±π} the wrist columns of J at C span the angular directions
w (LA ≡ WP axis) and t_WT only; n = w × t_WT is the missing one. Then
rank J = 2 + rank M with the 4 × 5 matrix M of eq. (1)'s columns d_0…d_4
and the n-components nᵀt_0…nᵀt_4 (see :mod:`.complete`). TR and TL split off
(TL adds the axial row, TR rotates everything about the tower axis, so we
put TR = 0), leaving the 3 × 4 matrix

    M' = [[d_TR, d_SH, d_UA, d_EL] (x, y rows);  [nᵀz, nᵀx_SH, nᵀz_UA, nᵀ(−x_EL)]].

J is singular ⇔ its four 3 × 3 minors vanish. :func:`wrist_minors` builds
them from the chain with symbolic lengths d3, d4, d5 (the frames of
``robot-spec.md``: SH about x, UA about z, EL about −x, LA about z);
:func:`check_family` proves, by reduction modulo a Gröbner basis of the
relation and cos² + sin² = 1, that every minor vanishes on a family branch.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

__all__ = [
    "SYMBOLS", "CS", "wrist_minors", "factored_minors", "relation_expressions", "check_family",
    "check_not_singular",
]

SH, UA, EL, LA = sp.symbols("SH UA EL LA", real=True)
d3, d4, d5 = sp.symbols("d3 d4 d5", positive=True)
SYMBOLS = {"SH": SH, "UA": UA, "EL": EL, "LA": LA, "d3": d3, "d4": d4, "d5": d5}
#: cos and sin of each joint as polynomial variables (c_q² + s_q² = 1 imposed where needed).
CS = {q: sp.symbols(f"c_{q} s_{q}") for q in (SH, UA, EL, LA)}
_DOMAIN = sp.QQ.frac_field(d3, d4, d5)


def _rx(q, sign=1):
    c, s = CS[q]
    s = sign * s
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rz(q):
    c, s = CS[q]
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@lru_cache(maxsize=1)
def wrist_minors() -> tuple[sp.Expr, ...]:
    """The four 3 × 3 minors of M' (dropping TR, SH, UA, EL in turn), as polynomials in
    c_q = cos q, s_q = sin q and d3, d4, d5."""
    X, Y, Z = sp.Matrix([1, 0, 0]), sp.Matrix([0, 1, 0]), sp.Matrix([0, 0, 1])
    O = sp.zeros(3, 1)
    R3 = _rx(SH)
    A = O + R3 * X * d3
    R4 = R3 * _rz(UA)
    B = A + R4 * Z * d4
    R5 = R4 * _rx(EL, -1)  # EL turns about −x
    C = B + R5 * Z * d5
    n = R5 * _rz(LA) * Y  # w × t_WT for WT = 0 (±n for WT = π)
    cols = []
    for axis, point in ((Z, O), (X, O), (R3 * Z, A), (-R4 * X, B)):
        d = axis.cross(C - point)
        cols.append(sp.Matrix([d[0], d[1], (n.T * axis)[0]]))
    Mp = sp.Matrix.hstack(*cols)
    return tuple(sp.expand(Mp[:, [i for i in range(4) if i != drop]].det()) for drop in range(4))


def factored_minors() -> tuple[sp.Expr, ...]:
    """The minors in trigonometric form, factored (slow: ~1 min; for documentation)."""
    back = {}
    for q, (c, s) in CS.items():
        back[c], back[s] = sp.cos(q), sp.sin(q)
    return tuple(sp.factor(sp.trigsimp(m.subs(back))) for m in wrist_minors())


def relation_expressions() -> dict[str, tuple[dict, sp.Expr]]:
    """Family name → (pinned (cos, sin) values, relation polynomial = 0), as in :mod:`.complete`."""
    (cs, ss), (cu, su), (ce, se), (cl, sl) = CS[SH], CS[UA], CS[EL], CS[LA]
    g = sl * cu + su * ce * cl
    sin_ua_pl = su * cl + cu * sl  # sin(UA + LA)
    sin_ua_ml = su * cl - cu * sl  # sin(UA − LA)
    return {
        "W0": ({cs: 1, ss: 0}, g),
        "W0(π)": ({cs: -1, ss: 0}, g),
        "W90": ({cs: 0, ss: 1}, d3 * g + d4 * se * cl),
        "W90(-)": ({cs: 0, ss: -1}, d3 * g + d4 * se * cl),
        "WE0": ({ce: 1, se: 0}, d3 * d5 * su * sin_ua_pl - d4 * (d4 + d5) * ss * cs * sl),
        "WEπ": ({ce: -1, se: 0}, d3 * d5 * su * sin_ua_ml - d4 * (d4 - d5) * ss * cs * sl),
    }


def check_family(name: str) -> bool:
    """True iff every minor of M' lies in the ideal (relation, c² + s² − 1 of the unpinned
    joints) on the branch, i.e. the branch (with WT ∈ {0, ±π}) is singular identically —
    a proof, not a sample."""
    pins, rel = relation_expressions()[name]
    gens = [v for q in (SH, UA, EL, LA) for v in CS[q] if v not in pins]
    circles = [CS[q][0] ** 2 + CS[q][1] ** 2 - 1 for q in (SH, UA, EL, LA) if CS[q][0] not in pins]
    G = sp.groebner([sp.expand(rel.subs(pins))] + circles, *gens, order="grevlex", domain=_DOMAIN)
    for m in wrist_minors():
        if G.reduce(sp.expand(m.subs(pins)))[1] != 0:
            return False
    return True


def check_not_singular(name: str) -> bool:
    """Control: with the relation dropped, the minors do *not* all reduce to 0
    (so :func:`check_family` can fail)."""
    pins, _ = relation_expressions()[name]
    gens = [v for q in (SH, UA, EL, LA) for v in CS[q] if v not in pins]
    circles = [CS[q][0] ** 2 + CS[q][1] ** 2 - 1 for q in (SH, UA, EL, LA) if CS[q][0] not in pins]
    G = sp.groebner(circles, *gens, order="grevlex", domain=_DOMAIN)
    return any(G.reduce(sp.expand(m.subs(pins)))[1] != 0 for m in wrist_minors())
