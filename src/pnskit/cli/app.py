"""The typer application every sub-command registers on, and the command line's conventions.

Conventions (every sub-command follows them; :mod:`.map_cmd` and :mod:`.run_cmd` show how):

* Register with :func:`command` (not ``app.command``): flags are then shown as
  flags in ``--help`` (no ``<bool>``), and a :class:`pnskit.errors.PnskitError`
  raised by the body becomes one line on stderr.
* Bad input is **one line on stderr**, ``pnskit <command>: error: <what is wrong>;
  <what is valid>``, and **exit code 2** (:data:`EXIT_USAGE`): call :func:`fail`,
  or let an :class:`~pnskit.errors.InputError` (unknown name, bad value),
  :class:`~pnskit.errors.URDFError` (missing or malformed file) or
  :class:`~pnskit.errors.ModelError` propagate. Typer's own usage errors (an
  unknown option, a value of the wrong type) are printed the same way.
* A failure of the computation itself (:class:`~pnskit.errors.SolverError`,
  :class:`~pnskit.errors.SimulationError`) is one line and exit code 1
  (:data:`EXIT_FAILURE`); anything else is a bug and keeps its traceback.
* Options that do not apply together are refused, not ignored:
  :func:`refuse_unless` names the option and what it needs.
* Tables come from :mod:`.tables`: every numeric column has its unit, names are
  never cut (long cells wrap), and a legend states what each column means.
* Progress bars only on a terminal (:func:`show_progress`); on a pipe or in CI
  the output has no blank lines where they were.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Sequence
from typing import Any, NoReturn, TypeVar

import typer
from typer.core import TyperCommand, TyperGroup

try:  # typer ≥ 0.25 runs on its own copy of click
    from typer._click import exceptions as _exc
    from typer._click.globals import get_current_context
except ImportError:  # older typer runs on click itself
    from click import exceptions as _exc  # type: ignore[no-redef]
    from click import get_current_context  # type: ignore[no-redef]

from ..errors import InputError, ModelError, PnskitError, URDFError

__all__ = ["app", "command", "console", "err_console", "fail", "refuse_unless", "given", "show_progress",
           "EXIT_USAGE", "EXIT_FAILURE", "BadInput"]

#: Exit code of every refused input (as click's usage errors).
EXIT_USAGE = 2
#: Exit code when the computation itself failed (a solver or simulator error).
EXIT_FAILURE = 1

#: click ≥ 8.2 (and typer's copy) raise this for a bare ``pnskit``: the help, not an error.
_NO_ARGS_IS_HELP: Any = getattr(_exc, "NoArgsIsHelpError", type("_Never", (Exception,), {}))

#: pnskit's errors that mean "the input is wrong" (exit code 2).
INPUT_ERRORS: tuple[type[PnskitError], ...] = (InputError, URDFError, ModelError)

F = TypeVar("F", bound=Callable[..., Any])


class BadInput(_exc.UsageError):
    """A refused input: printed as one line by :class:`PnskitGroup`, exit code :data:`EXIT_USAGE`."""

    exit_code = EXIT_USAGE


class Failure(_exc.ClickException):
    """The computation failed (not the input): one line, exit code :data:`EXIT_FAILURE`."""

    exit_code = EXIT_FAILURE


def _flags_as_flags(params: Iterable[Any]) -> None:
    """An empty metavar for boolean flags, so that help shows ``--verify``, not ``--verify <bool>``."""
    for p in params:
        if getattr(p, "is_flag", False) and getattr(p, "metavar", "") is None:
            p.metavar = ""


class PnskitCommand(TyperCommand):
    """A sub-command: flags shown as flags; pnskit's input errors become :class:`BadInput`."""

    def get_help_option(self, ctx: Any) -> Any:
        opt = super().get_help_option(ctx)
        if opt is not None:
            _flags_as_flags([opt])
        return opt

    def get_params(self, ctx: Any) -> Any:
        params = super().get_params(ctx)
        _flags_as_flags(params)
        return params

    def invoke(self, ctx: Any) -> Any:
        try:
            return super().invoke(ctx)
        except INPUT_ERRORS as exc:
            raise BadInput(str(exc), ctx=ctx) from exc
        except PnskitError as exc:
            raise Failure(f"{type(exc).__name__}: {exc}") from exc
        except OSError as exc:  # a path given that cannot be written or read (--out into a missing folder, …)
            where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
            raise BadInput(f"cannot use{where}: {exc.strerror or exc}", ctx=ctx) from exc


class PnskitGroup(TyperGroup):
    """The ``pnskit`` group: every click error and refused input is one line on stderr."""

    def get_help_option(self, ctx: Any) -> Any:
        opt = super().get_help_option(ctx)
        if opt is not None:
            _flags_as_flags([opt])
        return opt

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None, complete_var: str | None = None,
             standalone_mode: bool = True, windows_expand_args: bool = True, **extra: Any) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False,
                                windows_expand_args=windows_expand_args, **extra)
        try:
            code = super().main(args, prog_name or "pnskit", complete_var, standalone_mode=False,
                                windows_expand_args=windows_expand_args, **extra)
        except _NO_ARGS_IS_HELP as exc:
            typer.echo(exc.ctx.get_help() if exc.ctx is not None else exc.format_message())
            sys.exit(0)
        except _exc.ClickException as exc:
            typer.echo(_one_line(exc), err=True)
            sys.exit(exc.exit_code)
        except typer.Abort:
            typer.echo("pnskit: aborted", err=True)
            sys.exit(EXIT_FAILURE)
        except INPUT_ERRORS as exc:  # raised outside a PnskitCommand (e.g. a command registered otherwise)
            typer.echo(f"pnskit: error: {exc}", err=True)
            sys.exit(EXIT_USAGE)
        sys.exit(code if isinstance(code, int) else 0)


def _one_line(exc: Any) -> str:
    """``pnskit <command>: error: <message>`` on one line (a pointer to ``--help`` for usage errors)."""
    ctx = getattr(exc, "ctx", None)
    where = ctx.command_path if ctx is not None else "pnskit"
    message = " ".join(exc.format_message().split())
    hint = ""
    if isinstance(exc, _exc.UsageError) and not isinstance(exc, BadInput):
        hint = f" (see '{where} --help')"
    return f"{where}: error: {message}{hint}"


app = typer.Typer(
    cls=PnskitGroup,
    help="pnskit: singularity-aware motion planning for redundant arms (PNS, on Pinocchio).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_show_locals=False,
)


@app.callback()
def main() -> None:
    """pnskit: singularity-aware motion planning for redundant arms."""


def command(name: str, **kwargs: Any) -> Callable[[F], F]:
    """Register a sub-command ``pnskit NAME`` on :data:`app` with pnskit's conventions (module doc)."""

    def register(fn: F) -> F:
        app.command(name, cls=PnskitCommand, **kwargs)(fn)
        return fn

    return register


def fail(message: str) -> NoReturn:
    """Refuse the input: ``message`` (what is wrong; what is valid) on one line of stderr, exit code 2."""
    raise BadInput(message, ctx=get_current_context(silent=True))


def given(ctx: Any, name: str) -> bool:
    """Whether the option ``name`` (its parameter name) was given on the command line (not a default)."""
    source = ctx.get_parameter_source(name)
    return source is not None and source.name not in ("DEFAULT", "DEFAULT_MAP")


def refuse_unless(ctx: Any, allowed: Iterable[str], mode: str) -> None:
    """Refuse every option given on the command line that is not in ``allowed``.

    Args:
        ctx: the command's context (``typer.Context`` parameter).
        allowed: parameter names that apply in this mode.
        mode: what the command is doing, for the message (e.g. ``"--verify (Table 1 on rtr6)"``).
    """
    allowed = set(allowed)
    params = {p.name: p for p in ctx.command.params if p.name}
    bad = [p for name, p in params.items() if name not in allowed and given(ctx, name)]
    if bad:
        opts = ", ".join(_opt(p) for p in bad)
        ok = ", ".join(_opt(params[n]) for n in params
                       if n in allowed and getattr(params[n], "param_type_name", "") == "option")
        fail(f"{opts} {'does' if len(bad) == 1 else 'do'} not apply to {mode}; options that do: {ok or 'none'}")


def _opt(p: Any) -> str:
    longs = [o for o in getattr(p, "opts", ()) if o.startswith("--")]
    return longs[0] if longs else str(p.name)


def console():
    """A rich console on stdout; wide enough for the tables when output is not a terminal (CI, pipes)."""
    from rich.console import Console

    c = Console()
    return c if c.is_terminal else Console(width=200)


def err_console():
    """A rich console on stderr (warnings the user should see even when stdout is piped)."""
    from rich.console import Console

    return Console(stderr=True)


def show_progress(console) -> bool:
    """Progress bars only on a terminal: a pipe or a CI log gets no bars and no blank lines where they were."""
    return bool(console.is_terminal)
