"""The PnskitError family: what each class is also caught as, and that every class
survives pickling (errors raised in Dask workers are sent back pickled)."""

import pickle

import pytest

import pnskit
from pnskit import errors
from pnskit.errors import (
    InputError,
    InputTypeError,
    LogNotFoundError,
    ModelError,
    PnskitError,
    SimulationError,
    SolverError,
    UnknownFrameError,
    UnknownJointError,
    UnknownNameError,
    URDFError,
    URDFNotFoundError,
)

ALSO = {
    InputError: (ValueError,),
    LogNotFoundError: (InputError, ValueError, FileNotFoundError),
    InputTypeError: (InputError, ValueError, TypeError),
    UnknownNameError: (InputError, ValueError, KeyError),
    UnknownFrameError: (UnknownNameError, ValueError, KeyError),
    UnknownJointError: (UnknownNameError, ValueError, KeyError),
    URDFError: (ValueError,),
    URDFNotFoundError: (URDFError, ValueError, FileNotFoundError),
    ModelError: (ValueError,),
    SolverError: (RuntimeError,),
    SimulationError: (RuntimeError,),
}


def test_every_exported_error_is_in_the_family_and_documented():
    exported = [getattr(errors, n) for n in errors.__all__]
    classes = [c for c in exported if not issubclass(c, Warning)]
    assert set(classes) == set(ALSO) | {PnskitError}
    assert set(exported) - set(classes) == {errors.URDFWarning} and issubclass(errors.URDFWarning, UserWarning)
    for cls in classes:
        assert issubclass(cls, PnskitError) and cls.__doc__ and len(cls.__doc__.split()) >= 8
        assert issubclass(cls, ALSO.get(cls, ()) or Exception)


@pytest.mark.parametrize("cls", sorted(ALSO, key=lambda c: c.__name__))
def test_errors_pickle(cls):
    exc = cls("j9", ("j1", "j2"), "in locked_joints") if issubclass(cls, UnknownNameError) else cls("bad thing")
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is cls and str(back) == str(exc)


def test_unknown_names_list_the_valid_ones_unquoted():
    arm = pnskit.load_arm()
    with pytest.raises(UnknownJointError) as info:
        arm.joint_index("XX")
    assert str(info.value) == f"unknown joint 'XX'; valid joints: {', '.join(arm.joint_names)}"
    assert info.value.joint == "XX" and info.value.valid == arm.joint_names
    with pytest.raises(KeyError):
        arm.frame_id("nope")
    e = UnknownNameError("x", ["a", "b"], kind="block")
    assert str(e) == "unknown block 'x'; valid blocks: a, b"
    assert str(pickle.loads(pickle.dumps(e))) == str(e)


def test_bad_input_is_an_input_error():
    arm = pnskit.load_arm()
    with pytest.raises(InputError, match="non-finite"):
        arm.jacobian([float("nan")] * arm.nq)
    with pytest.raises(InputError, match=r"shape \(8,\)"):
        arm.jacobian([0.0] * 3)
