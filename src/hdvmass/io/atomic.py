"""Atomic file writes: a temporary file beside the target, renamed over it once complete.

A failed or interrupted write leaves the previous file (or none) in place,
never a truncated one.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path


def atomic_save(path: str | os.PathLike[str], save: Callable[[str], object]) -> Path:
    """Call ``save(tmp_path)``, then rename the temporary file to ``path`` (created folders included)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        save(tmp)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; outputs are shared read-only
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
