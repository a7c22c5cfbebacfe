"""Parquet datasets: one long table per dataset, its provenance in the file metadata.

Writes are atomic: a dataset is written to a temporary file beside the
target and renamed over it only when complete, so an error half-way never
leaves a truncated or mixed file where a good one was.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from hdvmass.errors import DataError

METADATA_KEY = b"hdvmass"
SCHEMA_VERSION = 1


def write_dataset(path: str | Path, chunks: Iterable[pd.DataFrame], metadata: dict[str, Any],
                  shown_as: str | Path | None = None) -> int:
    """Write ``chunks`` (same columns) as one Parquet file; returns the row count. ``shown_as``: the name
    errors give the file (its target, where ``path`` is a staged file, :class:`hdvmass.io.atomic.StagedOutputs`)."""
    path = Path(path)
    shown = path if shown_as is None else shown_as
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {METADATA_KEY: json.dumps({"schema_version": SCHEMA_VERSION, **metadata}, default=_json_default)}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    writer = None
    rows = 0
    try:
        for chunk in chunks:
            table = pa.Table.from_pandas(chunk, preserve_index=False)
            if writer is None:
                schema = table.schema.with_metadata({**(table.schema.metadata or {}), **meta})
                # dictionary encoding only where values repeat: on noisy floats it costs 3x the write time
                repeating = [f.name for f in schema if not pa.types.is_floating(f.type)]
                writer = pq.ParquetWriter(tmp, schema, compression="snappy", use_dictionary=repeating)
            writer.write_table(table.cast(writer.schema))
            rows += table.num_rows
        if writer is None:
            raise DataError(f"{shown}: no data to write (the dataset has no scenarios)")
        writer.close()
        writer = None
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; datasets are shared read-only
        os.replace(tmp, path)
    finally:
        if writer is not None:
            writer.close()
        if os.path.exists(tmp):
            os.unlink(tmp)
    return rows


def _unreadable(path: Path, exc: Exception) -> DataError:
    return DataError(f"{path}: cannot be read as a Parquet dataset ({type(exc).__name__}: {exc}); expected a file "
                     "the generate or preprocess stage wrote (rerun the stage that writes it)")


def read_metadata(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: no such dataset file")
    if not path.is_file():
        raise DataError(f"{path}: is a folder; expected a dataset file")
    try:
        raw = pq.read_schema(path).metadata or {}
    except (pa.ArrowException, OSError) as exc:
        raise _unreadable(path, exc) from None
    if METADATA_KEY not in raw:
        raise DataError(f"{path}: not an hdvmass dataset (no '{METADATA_KEY.decode()}' metadata)")
    try:
        return json.loads(raw[METADATA_KEY])
    except ValueError as exc:
        raise _unreadable(path, exc) from None


def read_dataset(path: str | Path, columns: list[str] | None = None) -> tuple[pd.DataFrame, dict[str, Any]]:
    meta = read_metadata(path)
    try:
        return pd.read_parquet(path, columns=columns), meta
    except (pa.ArrowException, OSError) as exc:
        raise _unreadable(Path(path), exc) from None


def scenario_table(meta: dict[str, Any]) -> pd.DataFrame:
    return pd.DataFrame(meta["scenarios"])


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
