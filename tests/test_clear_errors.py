"""The last unclear errors: a bad map file names the file and what was expected; an unknown
key of ``avoidance_options`` is refused with the list of valid ones."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pnskit
from pnskit.avoidance import AvoidanceOptions
from pnskit.errors import InputError
from pnskit.singularity.singular_map import SingularMap


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("this is not json", "is not JSON (line 1, column 1"),
        ("[1, 2, 3]", "holds a JSON list, expected an object"),
        ('{"format": "something-else"}', "is not a pnskit-singular-map file (format='something-else')"),
        ('{"format": "pnskit-singular-map", "version": 999}', "map version 999 is not supported"),
    ],
)
def test_singular_map_load_names_the_file_and_what_it_expected(tmp_path, content, expected):
    path = tmp_path / "broken-map.json"
    path.write_text(content)
    with pytest.raises(InputError) as info:
        SingularMap.load(path)
    msg = str(info.value)
    assert str(path) in msg
    assert expected in msg


def test_singular_map_load_of_a_missing_file(tmp_path):
    path = tmp_path / "nowhere.json"
    with pytest.raises(InputError, match="no such map file") as info:
        SingularMap.load(path)
    assert str(path) in str(info.value)


def test_singular_map_load_names_missing_fields(tmp_path, arm):
    from pnskit.singularity.singular_map import MAP_FORMAT, MAP_VERSION

    path = tmp_path / "partial.json"
    path.write_text(json.dumps({"format": MAP_FORMAT, "version": MAP_VERSION, "robot": "rtr6"}))
    with pytest.raises(InputError) as info:
        SingularMap.load(path, arm)
    msg = str(info.value)
    assert str(path) in msg and "lacks the field(s) fingerprint, model, frame" in msg


def test_unknown_avoidance_option_lists_the_valid_keys(arm):
    with pytest.raises(InputError) as info:
        pnskit.PNS(arm, avoid_singularities=True, avoidance_options={"d_safe": 0.3, "dsafe": 0.2})
    msg = str(info.value)
    assert msg.startswith("unknown avoidance option 'dsafe'; valid keys: mode, d_safe, d_circ")
    assert "singularity_avoidance()" not in msg  # not the internal function's TypeError
    for key in ("braking", "ratio_min", "floor"):
        assert key in AvoidanceOptions.names() and key in msg


def test_avoidance_options_must_be_a_mapping(arm):
    with pytest.raises(InputError, match="avoidance_options must be an AvoidanceOptions or a dict of options, got list"):
        pnskit.PNS(arm, avoid_singularities=True, avoidance_options=["d_safe"])


def test_valid_avoidance_options_still_work(arm):
    solver = pnskit.PNS(arm, avoid_singularities=True, avoidance_options={"d_safe": 0.25, "d_circ": 0.05})
    assert solver.avoid_singularities


def test_avoidance_is_terms_passed_in(arm):
    """avoid_singularities=True is sugar over exactly the terms of pnskit.avoidance.terms: one class,
    the same rows and preferences (types, order, parameters) and the same steps, bit for bit."""
    from pnskit.avoidance import terms

    options = AvoidanceOptions(d_safe=0.25, d_circ=0.08)
    sugar = pnskit.PNS(arm, avoid_singularities=True, avoidance_options=options)
    t = terms(arm, options)
    explicit = pnskit.PNS(arm, preferences=t.preferences, constraints=t.constraints)
    as_dict = pnskit.PNS(arm, avoid_singularities=True, avoidance_options={"d_safe": 0.25, "d_circ": 0.08})
    assert type(sugar) is type(explicit) is pnskit.pns.PNS is pnskit.avoidance.PNS is pnskit.PNS
    for s in (sugar, as_dict):
        assert [type(c) for c in s.constraints] == [type(c) for c in explicit.constraints]
        assert [type(p) for p in s.preferences] == [type(p) for p in explicit.preferences]
        assert s.constraints[0].d_safe == 0.25 and s.constraints[0].d_circ == 0.08
    q = np.r_[0.0, 0.3, 0.05, 0.4, 0.02, 0.3, 0.05, 0.1]  # near the map: force, sphere and guard act
    xdot = np.array([0.05, -0.02, 0.03, 0.0, 0.1, 0.0])
    qd = np.zeros(arm.nq)
    for _ in range(5):
        a = sugar.step(q, xdot, qdot_prev=qd, dt=1e-3).qdot
        b = explicit.step(q, xdot, qdot_prev=qd, dt=1e-3).qdot
        assert np.array_equal(a, b)
        qd, q = a, q + 1e-3 * a
    with pytest.raises(InputError, match="gain must be a positive"):
        AvoidanceOptions(gain=0.0)
    with pytest.raises(InputError, match="braking must be a fraction"):
        AvoidanceOptions(braking="yes")
    paper = AvoidanceOptions.paper()
    assert paper.braking is None and paper.ratio_min is None and AvoidanceOptions.paper(options) is options
