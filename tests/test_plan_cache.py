"""What the planners keep per arm across calls: the arm's collision bodies and self-collision pairs
(:class:`pnskit.collision.CollisionModel`) and its compiled chains (:meth:`pnskit.Arm.chain_kernel`).

Oracles: a model built without the cache (its geometry model passed explicitly, so the pairs are
filtered afresh), coal's verdicts on seeded configurations, a fresh ``ChainKernel.from_model``, and an
SRDF rewritten on disk (the cache must see it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pnskit import load_arm
from pnskit.collision import CollisionModel, Obstacle, _arm_geometry, read_srdf_disabled
from pnskit.errors import UnknownFrameError
from pnskit.kernel import ChainKernel

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def arm():
    return load_arm()


def _verdicts(cm: CollisionModel, Q: np.ndarray, clearance: float) -> list[bool]:
    return [cm.in_collision(q, clearance) for q in Q]


def test_a_cached_collision_model_equals_a_fresh_one(arm):
    box = Obstacle.box([0.3, 0.3, 0.3], [0.45, 0.0, 0.5])
    first = CollisionModel(arm, [box])
    cached = CollisionModel(arm, [box])  # the arm's bodies and pairs from the cache
    fresh = CollisionModel(arm, [box], geometry_model=_arm_geometry(arm))  # filtered afresh
    assert cached.pairs == first.pairs == fresh.pairs and cached.names == fresh.names
    Q = arm.random_configuration(np.random.default_rng(5), 60)
    ref = _verdicts(fresh, Q, 0.01)
    assert _verdicts(cached, Q, 0.01) == ref and any(ref) and not all(ref)
    assert np.array_equal(cached.distances(Q[0]), fresh.distances(Q[0]))


def test_the_cache_keeps_no_obstacle_of_an_earlier_scene(arm):
    """The obstacles go into a copy: a model without them afterwards has the self pairs only."""
    before = CollisionModel(arm)
    CollisionModel(arm, [Obstacle.sphere(0.2, [0.4, 0.0, 0.4]), Obstacle.box([0.1, 0.1, 0.1], [0.0, 0.5, 0.5])])
    after = CollisionModel(arm)
    assert after.pairs == before.pairs and after.geometry_model.ngeoms == before.n_arm
    assert not any("obstacle" in a or "obstacle" in b for a, b in after.pairs)


def test_a_rewritten_srdf_is_read_again(arm, tmp_path):
    srdf = tmp_path / "arm.srdf"
    text = (ROOT / "robot" / "rtr6.srdf").read_text()
    srdf.write_text(text)
    full = CollisionModel(arm, srdf=srdf)
    assert full.pairs == CollisionModel(arm).pairs  # the same file as the one beside the URDF
    disabled = sorted(read_srdf_disabled(srdf), key=sorted)
    assert len(disabled) >= 2
    lines = [ln for ln in text.splitlines() if "disable_collisions" not in ln]
    srdf.write_text("\n".join(lines) + "\n")  # every pair enabled again
    more = CollisionModel(arm, srdf=srdf)
    assert len(more.pairs) > len(full.pairs) and set(full.pairs) < set(more.pairs)
    assert more.pairs == CollisionModel(arm, srdf=srdf, geometry_model=_arm_geometry(arm)).pairs


def test_the_compiled_chain_is_read_once_and_equals_a_fresh_one(arm):
    fid = arm.frame_id(arm.end_frame)
    a, b = arm.chain_kernel(fid), arm.chain_kernel(fid)
    assert a is b
    assert np.array_equal(a.chain, ChainKernel.from_model(arm.model, fid).chain)


def test_the_compiled_chain_is_found_by_name_index_or_default_and_bad_frames_are_named(arm):
    fid = arm.frame_id(arm.end_frame)
    assert arm.chain_kernel() is arm.chain_kernel(arm.end_frame) is arm.chain_kernel(np.int64(fid))
    for bad in (arm.frame_id, -1, arm.model.nframes, "no such frame", True, 1.5):
        with pytest.raises(UnknownFrameError, match="unknown frame"):
            arm.chain_kernel(bad)
