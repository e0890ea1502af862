"""load_arm on broken URDFs: one URDFError naming the file and the problem, and no
urdfdom output on the process's stderr (checked at the file-descriptor level)."""

import json
import re
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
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
    with pytest.warns(URDFWarning, match=r"no_mass\.urdf.*must have a mass element") as rec:
        arm = pnskit.load_arm(path)
    assert arm.joint_names == ("j1",)
    assert [w.filename for w in rec] == [__file__]  # said at the line that called load_arm


def test_valid_files_pass_the_check():
    check_urdf(pnskit.default_urdf_path())
    erd = pytest.importorskip("example_robot_data.robots_loader")
    for loader in (erd.UR5Loader, erd.PandaLoader):
        check_urdf(Path(loader().df_path))


# ------------------------------------------------------------ checked before Pinocchio
#: A link ('b') that is the child of two joints ('j1', 'ja') while j1, j2, jb close a cycle
#: through the root 'a': urdfdom (Pinocchio 4.1) dies of a segmentation fault on it.
LOOP = _robot("abcd", _joint("j1", "a", "b"), _joint("j2", "b", "c"), _joint("ja", "d", "b"),
              _joint("jb", "c", "a"))


def test_loop_is_refused_before_pinocchio_parses_it(tmp_path):
    """In fresh processes: load_arm raises one URDFError naming the file, the link and both joints
    (exit 1, not a signal), and ``pnskit map --robot`` refuses it in one line (exit 2); Pinocchio
    given the same file does not load it (on 4.1 it crashes: the reason for the pre-check)."""
    path = tmp_path / "loop.urdf"
    path.write_text(LOOP)
    code = "import sys, pnskit; pnskit.load_arm(sys.argv[1])"
    proc = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("pnskit.errors.URDFError: URDF ") and str(path) in last, last
    assert "link 'b' is the child of two joints ('j1', 'ja')" in last, last
    cli = Path(sys.executable).with_name("pnskit")
    res = subprocess.run([str(cli), "map", "--robot", str(path)], capture_output=True, text=True, timeout=120,
                         stdin=subprocess.DEVNULL)
    assert res.returncode == 2 and res.stdout == "", (res.returncode, res.stdout, res.stderr)
    assert res.stderr.splitlines() == [f"pnskit map: error: URDF {path} is not valid: link 'b' is the child "
                                       "of two joints ('j1', 'ja')"], res.stderr
    raw = subprocess.run([sys.executable, "-c", "import sys, pinocchio; pinocchio.buildModelFromUrdf(sys.argv[1])",
                          str(path)], capture_output=True, text=True, timeout=120)
    assert raw.returncode != 0


def test_structure_check_reads_only_the_robots_own_joints(tmp_path):
    """A <transmission>'s <joint> is not a joint of the tree (no false 'child of two joints')."""
    text = _robot("ab", _joint("j1", "a", "b")).replace(
        "</robot>", '<transmission name="t"><joint name="j1"><hardwareInterface>x</hardwareInterface>'
                    "</joint></transmission></robot>")
    path = tmp_path / "transmission.urdf"
    path.write_text(text)
    assert pnskit.load_arm(path).joint_names == ("j1",)


# ------------------------------------------------------------------ mimic joints
def _mimic(leader, multiplier="2", offset="0"):
    return f'<axis xyz="0 0 1"/>{LIMIT}<mimic joint="{leader}" multiplier="{multiplier}" offset="{offset}"/>'


def _gripper_arm():
    """j1 j2 j3 in series to 'hand', which carries two fingers: f1 and f2 = −1·f1 (mimic)."""
    return _robot(["a", "b", "c", "hand", "l", "r"], _joint("j1", "a", "b"), _joint("j2", "b", "c"),
                  _joint("j3", "c", "hand"), _joint("f1", "hand", "l", kind="prismatic"),
                  _joint("f2", "hand", "r", kind="prismatic", extra=_mimic("f1", "-1")))


def test_mimic_joint_in_the_chain_is_refused_with_the_way_out(tmp_path):
    """j3 = 2·j2 on a serial chain: a ModelError naming j3, its leader and locked_joints; with
    j3 locked the arm loads (2 joints) and equals Pinocchio's model of the file with j3 held at 0."""
    import pinocchio as pin

    path = tmp_path / "coupled.urdf"
    path.write_text(_robot("abcd", _joint("j1", "a", "b"), _joint("j2", "b", "c"),
                           _joint("j3", "c", "d", extra=_mimic("j2"))))
    with pytest.raises(pnskit.ModelError, match=r"joint 'j3' mimics 'j2' \(j3 = 2·j2 \+ 0\).*"
                                                r"locked_joints=\['j3'\]") as info:
        pnskit.load_arm(path)
    assert str(path) in str(info.value)
    arm = pnskit.load_arm(path, locked_joints=["j3"])
    assert arm.joint_names == ("j1", "j2")
    full = pin.buildModelFromUrdf(str(path))  # Pinocchio's own reading: j3 an independent joint
    q = np.array([0.3, -0.7])
    data = full.createData()
    pin.framesForwardKinematics(full, data, np.array([0.3, -0.7, 0.0]))
    d = full.getFrameId("d")
    assert np.allclose(arm.placement(q, "d").homogeneous, data.oMf[d].homogeneous, atol=1e-12)


def test_mimic_fingers_below_the_chain_are_locked_with_a_note(tmp_path):
    path = tmp_path / "gripper.urdf"
    path.write_text(_gripper_arm())
    with pytest.warns(URDFWarning, match=r"joint 'f2' mimics 'f1' \(f2 = -1·f1 \+ 0\).*locked at 0") as rec:
        arm = pnskit.load_arm(path, locked_joints=["f1"])
    assert arm.joint_names == ("j1", "j2", "j3") and len(rec) == 1
    assert rec[0].filename == __file__  # said at the line that called load_arm
    with pytest.warns(URDFWarning, match="its leader 'f1' stays free"):
        assert pnskit.load_arm(path).joint_names == ("j1", "j2", "j3", "f1")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # locked by the caller: no note
        assert pnskit.load_arm(path, locked_joints=["f1", "f2"]).nq == 3


def test_a_fixed_joint_with_mimic_is_no_coupling(tmp_path):
    """A ``fixed`` joint that carries a ``<mimic>`` (MotionBenchMaker's spherized Panda: both
    fingers fixed, the second "mimicking" the first) moves nothing: it loads, no note, no lock."""
    path = tmp_path / "fixed_mimic.urdf"
    path.write_text(_robot(["a", "b", "c", "hand", "l", "r"], _joint("j1", "a", "b"), _joint("j2", "b", "c"),
                           _joint("j3", "c", "hand"), _joint("f1", "hand", "l", kind="fixed"),
                           _joint("f2", "hand", "r", kind="fixed", extra='<mimic joint="f1"/>')))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert pnskit.load_arm(path).joint_names == ("j1", "j2", "j3")


def test_mimic_naming_no_joint_is_a_urdf_error(tmp_path):
    path = tmp_path / "bad_mimic.urdf"
    path.write_text(_robot("abc", _joint("j1", "a", "b"), _joint("j2", "b", "c", extra=_mimic("nope"))))
    with pytest.raises(URDFError, match="joint 'j2' mimics 'nope', which is not a joint"):
        pnskit.load_arm(path)
