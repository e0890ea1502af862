"""load_arm on broken URDFs: one URDFError naming the file and the problem, and no
urdfdom output on the process's stderr (checked at the file-descriptor level)."""

import json
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import pnskit
from pnskit.arm import check_urdf
from pnskit.errors import PnskitError, URDFError, URDFNotFoundError, URDFWarning

LIMIT = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'


def _joint(name, parent, child, kind="revolute", extra=f'<axis xyz="0 0 1"/>{LIMIT}'):
    return f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>'


def _robot(links, *joints):
    return '<robot name="x">' + "".join(f'<link name="{n}"/>' for n in links) + "".join(joints) + "</robot>"


#: name -> (file text, what the message must say)
BROKEN = {
    "broken_xml": ("<robot name='x'><link name='a'><joint></robot", r"not well-formed XML: .*line"),
    "empty": ("", "not well-formed XML"),
    "not_robot": ("<foo/>", "the root element is <foo>, not <robot>"),
    "unnamed_robot": ('<robot><link name="a"/></robot>', "has no name"),
    "missing_link": (_robot("a", _joint("j1", "a", "b")), "joint 'j1': child link 'b' is not defined"),
    "two_roots": (_robot("abc", _joint("j1", "a", "b")), r"2 root links \(a, c\)"),
    "two_parents": (_robot("abc", _joint("j1", "a", "c"), _joint("j2", "b", "c")),
                    r"link 'c' is the child of two joints \('j1', 'j2'\)"),
    "cycle": (_robot("abc", _joint("j1", "b", "c"), _joint("j2", "c", "b")), "cycle"),
    "duplicate_link": (_robot("aab", _joint("j1", "a", "b")), "link names used more than once: a"),
    "no_limit": (_robot("ab", _joint("j1", "a", "b", extra='<axis xyz="0 0 1"/>')),
                 "revolute joint 'j1' has no <limit>"),
    "limit_without_effort": (_robot("ab", _joint("j1", "a", "b", extra='<limit velocity="1"/>')),
                             "the <limit> of joint 'j1' lacks effort"),
    "unknown_type": (_robot("ab", _joint("j1", "a", "b", kind="spinny")), "joint 'j1' has type 'spinny'"),
    "bad_number": (_robot("ab", _joint("j1", "a", "b", extra=f'<origin xyz="0 zero 1"/>{LIMIT}')),
                   r"<origin xyz='0 zero 1'> of joint 'j1'"),
}


@pytest.fixture
def broken(tmp_path):
    paths = {}
    for name, (text, _) in BROKEN.items():
        paths[name] = tmp_path / f"{name}.urdf"
        paths[name].write_text(text)
    return paths


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_broken_urdf_names_file_and_problem(broken, name):
    path = broken[name]
    with pytest.raises(URDFError, match=BROKEN[name][1]) as info:
        pnskit.load_arm(path)
    assert str(path) in str(info.value)
    assert isinstance(info.value, ValueError) and isinstance(info.value, PnskitError)
    with pytest.raises(URDFError, match=BROKEN[name][1]):  # the check alone says the same
        check_urdf(path)


def test_no_urdfdom_output_on_stderr(broken):
    """In a fresh process, stderr stays empty while load_arm rejects every broken file;
    the same files given straight to Pinocchio do make urdfdom print (so the check sees it)."""
    script = textwrap.dedent(
        """
        import json, os, sys
        import pinocchio as pin
        import pnskit
        paths = json.loads(sys.argv[1])
        out = {}
        for name, path in paths.items():
            try:
                pnskit.load_arm(path)
                out[name] = "loaded"
            except pnskit.URDFError as exc:
                out[name] = str(exc)
        sys.stderr.flush()
        os.write(2, b"--- raw pinocchio\\n")
        for path in paths.values():
            try:
                pin.buildModelFromUrdf(path)
            except Exception:
                pass
        print(json.dumps(out))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script, json.dumps({k: str(v) for k, v in broken.items()})],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    ours, raw = proc.stderr.split("--- raw pinocchio\n")
    assert ours == "", f"load_arm let this reach stderr:\n{ours}"
    assert "urdf_parser" in raw and "Error:" in raw  # urdfdom does talk when not captured
    messages = json.loads(proc.stdout)
    for name, (_, pattern) in BROKEN.items():
        assert re.search(pattern, messages[name]) and broken[name].name in messages[name]


def test_missing_file(tmp_path):
    with pytest.raises(URDFNotFoundError, match="nope.urdf") as info:
        pnskit.load_arm(tmp_path / "nope.urdf")
    assert isinstance(info.value, FileNotFoundError) and isinstance(info.value, URDFError)


def test_accepted_file_with_urdfdom_complaints_warns(tmp_path):
    """urdfdom accepts a link whose <inertial> lacks a mass but complains on stderr:
    the complaint becomes a URDFWarning naming the file, and the model is built."""
    text = _robot("b", _joint("j1", "a", "b")).replace(
        '<link name="b"/>',
        '<link name="a"><inertial><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
        '<link name="b"/>',
    )
    path = tmp_path / "no_mass.urdf"
    path.write_text(text)
    with pytest.warns(URDFWarning, match=r"no_mass\.urdf.*must have a mass element"):
        arm = pnskit.load_arm(path)
    assert arm.joint_names == ("j1",)


def test_valid_files_pass_the_check():
    check_urdf(pnskit.default_urdf_path())
    erd = pytest.importorskip("example_robot_data.robots_loader")
    for loader in (erd.UR5Loader, erd.PandaLoader):
        check_urdf(Path(loader().df_path))
