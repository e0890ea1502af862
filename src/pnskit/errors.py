"""Exceptions raised by pnskit: one family under :class:`PnskitError`.

Every message names what is wrong (the argument, the file, the joint or frame)
and, where there is a finite set of valid choices, lists them.

The hierarchy (each class also derives from the built-in exception that callers
caught before the family existed, so ``except ValueError`` keeps working)::

    PnskitError                         (Exception)
    ├── InputError                      (ValueError)   bad argument value
    │   ├── UnknownNameError            (KeyError)     a name the model does not have
    │   │   ├── UnknownFrameError
    │   │   └── UnknownJointError
    │   ├── LogNotFoundError            (FileNotFoundError) no log at the path given
    │   └── InputTypeError              (TypeError)    an argument of the wrong kind
    ├── URDFError                       (ValueError)   URDF file cannot be used
    │   └── URDFNotFoundError           (FileNotFoundError)
    ├── ModelError                      (ValueError)   model outside what pnskit handles
    ├── SolverError                     (RuntimeError) a numerical backend failed
    └── SimulationError                 (RuntimeError) a simulated plant failed

    URDFWarning                         (UserWarning)  urdfdom complained, model built

Catch :class:`PnskitError` for "anything pnskit refused or could not do".
Mid-trajectory problems (infeasible rows, a singular pose) are *reported* in the
step results, not raised; these classes are for calls that cannot go on.
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = [
    "PnskitError",
    "InputError",
    "UnknownNameError",
    "UnknownFrameError",
    "UnknownJointError",
    "URDFError",
    "URDFNotFoundError",
    "LogNotFoundError",
    "InputTypeError",
    "ModelError",
    "SolverError",
    "SimulationError",
    "URDFWarning",
]


class PnskitError(Exception):
    """Root of pnskit's exceptions: catch it for any error raised by pnskit itself."""


class InputError(PnskitError, ValueError):
    """An argument has a bad value: non-finite entries (NaN/inf), a wrong shape or
    length, a value out of its range, or an unknown option. The message names the
    argument (and the offending entries or the valid choices).

    A ``ValueError``, so ``except ValueError`` catches it as before.
    """


class UnknownNameError(InputError, KeyError):
    """A name (of a frame, a joint, a family, ...) that is not among the valid ones.

    Both a ``ValueError`` (through :class:`InputError`) and a ``KeyError``, as a
    lookup by name is either. Attributes: ``name`` (what was asked for), ``valid``
    (the names that exist, in model order), ``kind`` (``"frame"``, ``"joint"``,
    ``"block"``, ...; a subclass fixes it, else pass ``kind=``).
    """

    kind = "name"

    def __init__(self, name: object, valid: Iterable[str], context: str = "", kind: str | None = None) -> None:
        self.name = name
        self.valid = tuple(valid)
        self.context = context
        if kind is not None:
            self.kind = kind
        where = f" {context}" if context else ""
        super().__init__(f"unknown {self.kind} {name!r}{where}; valid {self.kind}s: {', '.join(self.valid)}")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])

    def __reduce__(self):  # rebuilt from its parts (e.g. raised in a Dask worker), not from the message
        return (type(self), (self.name, self.valid, self.context, self.kind))


class UnknownFrameError(UnknownNameError):
    """A frame name that the model does not have; the message lists the valid ones.

    ``frame`` is the name asked for (an alias of ``name``).
    """

    kind = "frame"

    @property
    def frame(self) -> object:
        """The frame name that was asked for."""
        return self.name


class UnknownJointError(UnknownNameError):
    """A joint name that the model does not have; the message lists the valid ones.

    ``joint`` is the name asked for (an alias of ``name``).
    """

    kind = "joint"

    @property
    def joint(self) -> object:
        """The joint name that was asked for."""
        return self.name


class URDFError(PnskitError, ValueError):
    """A URDF file cannot be used: not well-formed XML, not a ``<robot>``, links or
    joints missing or inconsistent, no movable joint. The message names the file and
    the problem."""


class LogNotFoundError(InputError, FileNotFoundError):
    """No log (an ``.npz`` of ``Log.save``, or a spooled run's folder) at the path given (also a
    ``FileNotFoundError``); the message names the path."""


class InputTypeError(InputError, TypeError):
    """An argument of the wrong kind where an object with a given interface is expected (also a
    ``TypeError``), e.g. a constraint without a ``rows`` method; the message names it."""


class URDFNotFoundError(URDFError, FileNotFoundError):
    """The URDF file does not exist (also a ``FileNotFoundError``); the message names the path."""


class ModelError(PnskitError, ValueError):
    """The model does not fit what pnskit handles (e.g. it is not a serial chain of
    1-DOF joints, or lacks a frame an operation needs). The message says what to change."""


class SolverError(PnskitError, RuntimeError):
    """A numerical backend (a QP solver, LAPACK) failed in a way that cannot be
    reported as a solution status, e.g. a QP backend that raised. The message names
    the backend and its error."""


class SimulationError(PnskitError, RuntimeError):
    """A simulated plant could not go on (e.g. MuJoCo produced non-finite state, or
    the plant is used before ``reset``)."""


class URDFWarning(UserWarning):
    """urdfdom (Pinocchio's URDF parser) complained about elements of a file it still
    turned into a model, e.g. an ``<inertial>`` without ``<mass>`` or a ``<box>``
    without ``size``; the message names the file and quotes urdfdom."""


class MapWarning(UserWarning):
    """An arm could not be given a singular map (:func:`pnskit.avoidance.map_for_arm`: the mapper
    raised); its avoidance layer falls back to the manipulability gradient. The message names the
    arm and the mapper's error."""
