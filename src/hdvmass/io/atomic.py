"""Atomic file writes: a temporary file beside the target, renamed over it once complete.

A failed or interrupted write leaves the previous file (or none) in place,
never a truncated one. :class:`StagedOutputs` does the same for the files
of one stage together: a stage that fails on its third dataset leaves the
first two as they were, not new beside old.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import TracebackType


def atomic_save(path: str | os.PathLike[str], save: Callable[[str], object]) -> Path:
    """Call ``save(tmp_path)``, then rename the temporary file to ``path`` (created folders included)."""
    path = Path(path)
    if path.is_symlink():
        path = path.resolve()  # replace the file the link points to, not the link
    path.parent.mkdir(parents=True, exist_ok=True)
    # mkstemp creates 0600; a new output is shared read-only, a replaced one keeps its permissions
    mode = stat.S_IMODE(path.stat().st_mode) if path.is_file() else 0o644
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        save(tmp)
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def write_text_output(path: str | os.PathLike[str], text: str, option: str = "--out") -> Path:
    """``text`` to the output file a user named with ``option``, atomically; a folder, a missing folder, a
    read-only file or a failed write is a ConfigError naming it (an existing file there stays whole)."""
    from hdvmass.errors import ConfigError

    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{option} {path}: is a folder; expected a file path")
    if not path.parent.is_dir():
        raise ConfigError(f"{option} {path}: the folder {path.parent} does not exist; expected an existing folder")
    if path.exists() and not (path.stat().st_mode & stat.S_IWUSR):
        # the atomic rename would replace it all the same (it needs only the folder writable)
        raise ConfigError(f"{option} {path}: the existing file is read-only; expected a writable file")
    try:
        return atomic_save(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{option} {path}: could not write ({exc.strerror}); an existing file there is "
                          "unchanged") from None


class StagedOutputs:
    """The output files of one stage, put in place together.

    ``path(target)`` names a hidden file beside ``target`` to write instead
    (``.<name>.staged``); leaving the ``with`` block without an error renames
    every staged file over its target, and an error on the way removes them
    all, leaving every target as it was. The renames are not one atomic step,
    but each is, and none of them depends on the input."""

    def __init__(self) -> None:
        self._staged: dict[Path, Path] = {}

    def path(self, target: str | os.PathLike[str]) -> Path:
        target = Path(target)
        target.parent.mkdir(parents=True, exist_ok=True)
        staged = target.parent / f".{target.name}.staged"
        self._staged[target] = staged
        return staged

    def __enter__(self) -> StagedOutputs:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            if exc_type is None:
                for target, staged in self._staged.items():
                    if staged.exists():
                        os.replace(staged, target)
        finally:
            for staged in self._staged.values():
                if staged.exists():
                    staged.unlink()
