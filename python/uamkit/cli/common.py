"""What every ``uamkit`` subcommand shares: the error type and its one-line form, the exit
statuses, SIGTERM as an interrupt, the output-folder checks, the progress and count
options, and the table type of the parsers' texts (:class:`Texts`).

Exit statuses: 0 on success, 2 for bad usage or input, 1 when the work or the writing
fails, 130 after Ctrl-C (SIGINT) and 143 after SIGTERM.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, NoReturn

import uamkit
from uamkit.output import OutputFolderError, check_replaceable

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
#: Exit status after Ctrl-C (SIGINT): 128 + 2.
EXIT_INTERRUPTED = 130
#: Exit status after SIGTERM: 128 + 15.
EXIT_TERMINATED = 143


class Terminated(KeyboardInterrupt):
    """Raised by the CLI's SIGTERM handler: handled like Ctrl-C (every native run stops
    within milliseconds, staged output is removed), then exit 143."""


class CliError(Exception):
    """A failure reported as ``uamkit: error: <message>`` with exit ``status``."""

    def __init__(self, message: str, status: int = EXIT_USAGE) -> None:
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class Texts:
    """The texts of one parser, kept as data beside the code that builds it: the line in
    its parent's command list (``help``), its ``--help`` paragraph (``description``) and
    each argument's help by its name as given to ``add_argument`` (``args["--out"]``,
    ``args["scenario"]``). Presentation only: no behaviour reads them."""

    help: str = ""
    description: str = ""
    args: Mapping[str, str] = field(default_factory=dict)

    def __getitem__(self, name: str) -> str:
        """The help text of the argument ``name`` (a ``KeyError`` if it has none)."""
        return self.args[name]


#: The help text of ``--progress/--no-progress`` (every command with progress bars).
PROGRESS_HELP = "show progress bars on stderr (default: only when stderr is a terminal)"


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, ``uamkit: error: …``, exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"uamkit: error: {message} (see '{self.prog} --help')\n")


def jsonable(value: Any) -> Any:
    """:func:`uamkit.reproduce.jsonable`, imported when needed (it loads matplotlib, which
    would slow every command's start)."""
    from uamkit.reproduce import jsonable as convert

    return convert(value)


def _one_line(message: object) -> str:
    return " ".join(str(message).split())


def _version() -> str:
    return str(getattr(uamkit, "__version__", "unknown"))


# --- output folders -----------------------------------------------------------------


def prepare_out_dir(path: str | Path) -> Path:
    """Creates the output folder ``path`` if needed and checks that it is writable.

    Called before any simulation runs. Raises :class:`CliError` (exit 2) when the path
    is a file, cannot be created (e.g. it lies under a regular file) or is read-only.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise CliError(f"output folder '{out}' exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"cannot create output folder '{out}': {exc.strerror or exc}") from exc
    try:
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise CliError(f"output folder '{out}' is not writable: {exc.strerror or exc}") from exc
    return out


def prepare_result_dir(path: str | Path, kind: str = "run") -> Path:
    """Checks, before anything runs, that ``path`` can become a result folder of ``kind``
    (see :func:`uamkit.output.check_replaceable`: never a folder of another kind) and
    that its parent can be written; returns it. Nothing is created but the parent.
    Errors are :class:`CliError` (exit 2)."""
    try:
        out = check_replaceable(path, kind)
    except OutputFolderError as exc:
        raise CliError(_one_line(exc)) from exc
    parent = out.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(
            f"cannot create output folder '{path}': {exc.strerror or exc} ('{parent}')"
        ) from exc
    try:
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise CliError(
            f"output folder '{path}': cannot write into '{parent}': {exc.strerror or exc}"
        ) from exc
    return out


@contextlib.contextmanager
def _writing(what: str | Path) -> Iterator[None]:
    """A failed write (full disk, permission, a file-size limit) as one line, exit 1;
    the previous result is intact (the writers stage everything)."""
    try:
        yield
    except OutputFolderError as exc:
        raise CliError(_one_line(exc)) from exc
    except OSError as exc:
        reason = exc.strerror or _one_line(exc)
        raise CliError(
            f"writing '{what}' failed: {reason}; nothing was written and any previous "
            "result there is intact",
            EXIT_FAILURE,
        ) from exc


# --- options shared by several commands ---------------------------------------------


def _progress_enabled(flag: bool | None) -> bool:
    """``--progress``/``--no-progress`` if given, else whether stderr is a terminal."""
    if flag is not None:
        return flag
    return sys.stderr.isatty()


def _at_least(low: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``low`` (else one ``uamkit: error:`` line,
    exit 2, naming the option and the value)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an integer >= {low}, got '{text}'"
            ) from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {value}")
        return value

    parse.__name__ = f"integer >= {low}"
    return parse


def _count(bound_name: str) -> Callable[[str], int]:
    """An argparse ``type``: an integer inside the bound ``bound_name`` of
    :mod:`uamkit.limits` (else one ``uamkit: error:`` line, exit 2)."""
    from uamkit import limits

    bound: limits.Bound = getattr(limits, bound_name)
    at_least = _at_least(bound.lo)

    def parse(text: str) -> int:
        value = at_least(text)
        expected = bound.expected(value)
        if expected is not None:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {value}")
        return value

    parse.__name__ = f"integer in [{bound.lo}, {bound.hi}]"
    return parse


def _check_counts(args: argparse.Namespace, flags: Sequence[str]) -> None:
    """Every count option given (``--workers``, ``--samples``, …) inside its bound of
    :mod:`uamkit.limits`, before anything is created or started (exit 2)."""
    from uamkit import limits

    bad = limits.outside({flag: getattr(args, flag) for flag in flags})
    if bad is not None:
        flag, value, expected = bad
        raise CliError(f"--{flag.replace('_', '-')} must be {expected}, got {value}")


def check_run_args(args: argparse.Namespace, counts: Sequence[str]) -> None:
    """What argparse cannot check of a command that runs a campaign (``study run``,
    ``study compare-tuned``, ``study ablation``), before anything is created or started
    (exit 2): the options of :data:`uamkit.cli.options.BACKEND_ARGS` (``--scheduler``
    only with ``--backend dask``, ``--connect-timeout`` > 0), then the command's
    ``counts`` (:func:`_check_counts`; ``--workers`` among them) in their order."""
    _check_scheduler(args)
    if not args.connect_timeout > 0:
        raise CliError(f"--connect-timeout must be > 0 s, got {args.connect_timeout:g}")
    _check_counts(args, counts)


def execution_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The options of :data:`uamkit.cli.options.BACKEND_ARGS` and ``--progress`` as the keyword
    arguments of the campaign runners (``backend``, ``scheduler``, ``workers``,
    ``timeout``, ``progress``)."""
    return {
        "backend": args.backend,
        "scheduler": args.scheduler,
        "workers": args.workers,
        "timeout": args.connect_timeout,
        "progress": _progress_enabled(args.progress),
    }


@contextlib.contextmanager
def resumable_errors(
    what: str,
    kept: str,
    out: str | Path,
    bad_input: tuple[type[Exception], ...] = (),
    *,
    name_file: bool = True,
) -> Iterator[None]:
    """The errors of a command that runs into a resumable folder ``out`` (``study
    compare-tuned``, ``study ablation``) as CLI errors: a campaign or output-folder
    error as :func:`_study_error` says, a scenario error or one of ``bad_input`` one
    line (exit 2), and a failed write (``writing WHAT ['FILE'] failed: REASON; the
    finished KEPT are kept in 'OUT' (continue with --resume)``) exit 1."""
    from uamkit.study import CampaignError, StudyRunError

    one_line: tuple[type[Exception], ...] = (*bad_input, uamkit.ScenarioError)
    try:
        yield
    except (CampaignError, StudyRunError, OutputFolderError) as exc:
        raise _study_error(exc) from exc
    except one_line as exc:
        raise CliError(_one_line(exc)) from exc
    except OSError as exc:  # a full disk: every finished part is kept
        where = f" '{exc.filename}'" if name_file and exc.filename else ""
        raise CliError(
            f"writing {what}{where} failed: {exc.strerror or _one_line(exc)}; the "
            f"finished {kept} are kept in '{out}' (continue with --resume)",
            EXIT_FAILURE,
        ) from exc


def _check_scheduler(args: argparse.Namespace) -> None:
    """``--scheduler`` only with ``--backend dask`` (``study run``, ``tune``)."""
    if args.scheduler is not None and args.backend != "dask":
        raise CliError("--scheduler needs --backend dask")


def _study_error(exc: BaseException) -> CliError:
    """A campaign error as a CLI error (``study run``, ``tune``): bad input (the campaign,
    the folder, the scheduler address) exits 2, a failure while running exits 1."""
    from uamkit.study import CampaignError, StudyRunError

    if isinstance(exc, StudyRunError):
        return CliError(_one_line(exc), EXIT_USAGE if exc.usage else EXIT_FAILURE)
    if isinstance(exc, CampaignError | OutputFolderError | uamkit.ScenarioError):
        return CliError(_one_line(exc))
    if isinstance(exc, OSError):
        return CliError(
            f"writing the campaign failed: {exc.strerror or exc}; the finished chunks are "
            "kept (continue with --resume)",
            EXIT_FAILURE,
        )
    return CliError(_one_line(exc), EXIT_FAILURE)


# --- signals ------------------------------------------------------------------------


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated()


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` (a ``KeyboardInterrupt``) for the duration:
    native runs stop within milliseconds and staged output is removed, as for Ctrl-C.
    Only the main thread can install handlers; elsewhere this does nothing."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
