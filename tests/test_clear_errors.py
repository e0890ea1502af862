"""The last unclear errors: a bad map file names the file and what was expected; an unknown
key of ``avoidance_options`` is refused with the list of valid ones."""

from __future__ import annotations

import json

import pytest

import pnskit
from pnskit.avoidance.defaults import avoidance_option_names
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
        assert key in avoidance_option_names() and key in msg


def test_avoidance_options_must_be_a_mapping(arm):
    with pytest.raises(InputError, match="avoidance_options must be a dict of options, got list"):
        pnskit.PNS(arm, avoid_singularities=True, avoidance_options=["d_safe"])


def test_valid_avoidance_options_still_work(arm):
    solver = pnskit.PNS(arm, avoid_singularities=True, avoidance_options={"d_safe": 0.25, "d_circ": 0.05})
    assert solver.avoid_singularities


def test_a_wrapper_taking_any_keyword_is_not_second_guessed(arm, monkeypatch):
    import pnskit.avoidance.defaults as defaults

    seen = {}

    def wrapper(arm, **kw):
        seen.update(kw)
        return (), ()

    monkeypatch.setattr(defaults, "singularity_avoidance", wrapper)
    pnskit.PNS(arm, avoid_singularities=True, avoidance_options={"anything": 1})
    assert seen == {"anything": 1}
