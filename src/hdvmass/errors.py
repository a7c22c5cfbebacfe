"""User-facing errors: each names the bad value and what was expected."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterable

from pydantic import ValidationError


class HdvmassError(Exception):
    """Base of every error a user can cause; the CLI prints it without a traceback."""


class ConfigError(HdvmassError, ValueError):
    """A configuration value is missing, of the wrong type or out of range."""


class DataError(HdvmassError, ValueError):
    """Input data (a log, a dataset) is malformed: names the column and row."""


def require_number(value: object, key: str, lo: float, hi: float, expected: str) -> float:
    """``value`` as a float when it is a number with lo < value <= hi (NaN never is), else a ConfigError
    ``key = value: expected ...`` (a config file's true/false is not a number here)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo < value <= hi:
        raise ConfigError(f"{key} = {value!r}: expected {expected}")
    return float(value)


def reject_unknown_keys(where: str, keys: Iterable[object], allowed: Iterable[str]) -> None:
    """A ConfigError ``where: unknown key(s) [...]; allowed keys are [...]`` when ``keys`` holds a name
    outside ``allowed`` (a misspelt option must not fall back to its default without a word)."""
    allowed_set = set(allowed)
    unknown = sorted(str(k) for k in set(keys) - allowed_set)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; allowed keys are {sorted(allowed_set)}")


def format_validation_error(exc: ValidationError, prefix: str = "") -> str:
    """Turn pydantic's report into one line per bad key: key = value: expectation."""
    lines = []
    for err in exc.errors():
        key = ".".join(str(p) for p in err["loc"]) or "<root>"
        value = err.get("input")
        msg = err["msg"]
        if err["type"] == "missing":
            lines.append(f"{prefix}{key}: required key is missing")
        else:
            lines.append(f"{prefix}{key} = {value!r}: {msg}")
    return "\n".join(lines)


def os_error_line(exc: OSError) -> str:
    """One line for a file system's refusal (a full disk, no permission, a file where a folder should be):
    what the system said and the path(s) it said it of."""
    paths = [str(f) for f in (exc.filename, exc.filename2) if f is not None]
    what = exc.strerror or str(exc) or type(exc).__name__
    return f"{what}: {' -> '.join(repr(p) for p in paths)}" if paths else what


# what a command reports as one line instead of a traceback: a user's mistake, or the file system's refusal
USER_ERRORS = (HdvmassError, OSError)


def report_user_error(exc: BaseException) -> int:
    """Print ``exc`` (one of USER_ERRORS) as one ``error:`` line; the exit code: 2 for a bad input, 1 for
    the file system's refusal (:func:`run_user_command`)."""
    if isinstance(exc, HdvmassError):
        print(f"error: {exc}", file=sys.stderr)
        return 2
    assert isinstance(exc, OSError)
    print(f"error: {os_error_line(exc)}", file=sys.stderr)
    return 1


def run_user_command(work: Callable[[], object]) -> int:
    """Run ``work``; a user error prints one clear line and exits 2, never a traceback.

    A file system's refusal (an OSError: a full disk, a folder without write
    permission) prints one line too and exits 1: it is the machine's state,
    not a bad input, and a traceback would hide the path it names among
    library frames. The outputs are staged and put in place together
    (:mod:`hdvmass.io.atomic`), so what was written before stays as it was.

    Shared by the CLI and the stage scripts (which import it from here so that
    a stage does not depend on every CLI command's module).
    """
    try:
        work()
        sys.stdout.flush()  # so that a reader who has gone shows here, not in the interpreter's exit
    except BrokenPipeError:
        # stdout's reader has gone (`| head`): nothing left to tell it, and no error to report; what the
        # command wrote to files is complete. Point stdout at the null device so the exit's flush is quiet.
        _silence_stdout()
        return 1
    except USER_ERRORS as exc:
        return report_user_error(exc)
    return 0


def _silence_stdout() -> None:
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # a captured or replaced stdout has no descriptor
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)
