"""Virtual joint limits that keep a manifold out of the reachable box (paper, section 4, first option)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pnskit.avoidance import SingularityDistance, pinned_values, virtual_joint_limits
from pnskit.singularity import PUBLISHED

NAMES = [m.name for m in PUBLISHED]



def test_pinned_values_of_table1():
    L2 = PUBLISHED[NAMES.index("L2")]
    pv = pinned_values(L2)
    assert set(pv) == {"SH", "UA", "EL"}
    for v in pv.values():
        np.testing.assert_allclose(np.sort(v), [-math.pi, 0.0], atol=1e-12)
    A5 = PUBLISHED[NAMES.index("A5")]
    assert set(pinned_values(A5)) == {"SH", "EL", "WT"}  # UA ± LA is a relation, never a box
    L4 = PUBLISHED[NAMES.index("L4")]
    assert set(pinned_values(L4)) == {"SH", "UA", "EL"}
    assert len(pinned_values(L4)["EL"]) == 4


def test_l2_around_the_stretched_arm_cuts_el(arm):
    q = np.array([0.0, 0.3, 0.0, 0.0, 0.5, 0.3, 1.0, 0.0])
    vl = virtual_joint_limits(arm, q, ["L2"], margin=0.1)
    assert vl.cuts == {"L2": ("EL", (0.1, float(arm.upper[4])))}
    changed = np.flatnonzero((vl.lower != arm.lower) | (vl.upper != arm.upper))
    assert changed.tolist() == [arm.joint_index("EL")]
    lo, hi = vl.as_tuple()
    assert lo[4] == pytest.approx(0.1) and hi[4] == arm.upper[4]
    # negative EL: the other arc
    q[4] = -0.5
    vl = virtual_joint_limits(arm, q, ["L2"])
    assert vl.cuts["L2"][0] == "EL" and vl.cuts["L2"][1] == (float(arm.lower[4]), pytest.approx(-0.1))


@pytest.mark.parametrize("name", NAMES)
def test_box_keeps_distance_at_least_margin(arm, name):
    """Random starts off the manifold; the box contains q and every sample of it is ≥ margin away."""
    rng = np.random.default_rng(NAMES.index(name))
    sd = SingularityDistance([PUBLISHED[NAMES.index(name)]])
    done = 0
    for q in arm.random_configuration(rng, 20):
        try:
            vl = virtual_joint_limits(arm, q, [name], margin=0.1)
        except ValueError:
            continue  # q within the margin of every candidate's singular values
        assert np.all(vl.lower <= q) and np.all(q <= vl.upper)
        box = rng.uniform(vl.lower, vl.upper, (400, 8))
        corners = np.where(rng.random((64, 8)) < 0.5, vl.lower, vl.upper)
        d = sd.all_distances(np.vstack([box, corners]))[0][:, 0]
        assert d.min() >= 0.1 - 1e-12
        done += 1
    assert done >= 10


def test_several_manifolds_and_forced_joint(arm):
    q = np.array([0.0, 0.3, 0.4, 0.3, 0.5, 0.3, 1.0, 0.0])
    vl = virtual_joint_limits(arm, q, ["L2", "L3", "A5"])
    assert set(vl.cuts) == {"L2", "L3", "A5"}
    sd = SingularityDistance([PUBLISHED[NAMES.index(n)] for n in ("L2", "L3", "A5")])
    box = np.random.default_rng(0).uniform(vl.lower, vl.upper, (500, 8))
    assert sd.all_distances(box)[0].min() >= 0.1 - 1e-12
    forced = virtual_joint_limits(arm, q, ["L2"], joint="UA")
    assert forced.cuts["L2"][0] == "UA"


def test_bad_input(arm):
    on_l2 = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.3, 1.0, 0.0])
    with pytest.raises(ValueError, match="no single-joint cut"):
        virtual_joint_limits(arm, on_l2, ["L2"])
    q = np.array([0.0, 0.3, 0.4, 0.3, 0.5, 0.3, 1.0, 0.0])
    with pytest.raises(ValueError, match="unknown manifold"):
        virtual_joint_limits(arm, q, ["L9"])
    with pytest.raises(ValueError, match="not pinned"):
        virtual_joint_limits(arm, q, ["L2"], joint="LA")
    for margin in (0.0, -1.0, float("nan"), 2.0):
        with pytest.raises(ValueError):
            virtual_joint_limits(arm, q, ["L2"], margin=margin)
    with pytest.raises(ValueError):
        virtual_joint_limits(arm, np.full(8, np.nan), ["L2"])
    with pytest.raises(ValueError):
        virtual_joint_limits(arm, q, ["L2"], lower=np.zeros(3))


def test_constraint_is_the_joint_limit_class(arm):
    from pnskit.pns import JointLimits

    q = np.array([0.0, 0.3, 0.0, 0.0, 0.5, 0.3, 1.0, 0.0])
    c = virtual_joint_limits(arm, q, ["L2"]).constraint(arm, zone=0.1)
    assert isinstance(c, JointLimits)
    i = arm.joint_index("EL")
    qz = q.copy()
    qz[i] = 0.15  # inside the zone [0.1, 0.2] of the virtual lower limit
    v = np.zeros(8)
    v[i] = -0.3
    rows = c.rows(qz, v)
    assert rows is not None and rows.labels == ("limit:EL:lower",)
