"""Writing ``params.yaml``: the composition of ``conf/``, replaced atomically."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from hdvmass.io.atomic import write_text_output

HEADER = "# Composed from conf/ by `hdvmass compose-params`; edit conf/, not this file.\n"


def write_params(path: str | Path, params: dict[str, Any]) -> Path:
    """Write ``params`` to ``path`` atomically (the previous file stays whole if anything fails)."""
    return write_text_output(path, HEADER + yaml.safe_dump(params, sort_keys=False))
