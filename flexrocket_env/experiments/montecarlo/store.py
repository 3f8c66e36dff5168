"""Campaign results on disk: one Parquet file per finished batch, resume, reading back.

Each finished batch is written at once as ``runs/part-BBBBBB.parquet`` (temporary file, then
rename, :func:`flexrocket_env.atomic.write_atomic`), so an interrupted campaign resumes with
the batches it lacks; ``config.yaml`` beside them is the resolved campaign.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from flexrocket_env.atomic import write_atomic

from .errors import MonteCarloError, require

__all__ = ["check_resume", "done_batches", "read_results", "versions", "write_part"]


def _part_path(out: Path, b: int) -> Path:
    return out / "runs" / f"part-{b:06d}.parquet"


def _to_table(cols: Mapping[str, Any]) -> Any:
    import pyarrow as pa

    arrays = {}
    for k, v in cols.items():
        if k.startswith("trace_"):
            lens = np.array([len(x) for x in v], dtype=np.int32)
            offsets = np.concatenate([[0], np.cumsum(lens)]).astype(np.int32)
            values = np.concatenate(v).astype(np.float32) if len(v) else np.zeros(0, np.float32)
            arrays[k] = pa.ListArray.from_arrays(pa.array(offsets), pa.array(values))
        else:
            arrays[k] = pa.array(np.asarray(v))
    return pa.table(arrays)


def write_part(out: Path, result: Mapping[str, Any]) -> Path:
    """Write one finished batch atomically (:func:`flexrocket_env.atomic.write_atomic`)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = pa.BufferOutputStream()
    pq.write_table(_to_table(result["columns"]), buf)
    return write_atomic(_part_path(out, int(result["batch"])), buf.getvalue().to_pybytes())


def done_batches(out: Path) -> set[int]:
    """Batches with a complete part file (temporary files of a crash are ignored)."""
    d = Path(out) / "runs"
    if not d.is_dir():
        return set()
    return {int(p.name[5:11]) for p in d.glob("part-??????.parquet")}


def read_results(out: str | Path, traces: bool = False) -> Any:
    """All finished runs as one pyarrow Table sorted by run_id (traces only if asked).

    Raises :class:`MonteCarloError` on duplicated run ids.
    """
    require("pyarrow")
    import pyarrow as pa
    import pyarrow.parquet as pq

    d = Path(out) / "runs"
    parts = sorted(d.glob("part-??????.parquet")) if d.is_dir() else []
    tables = []
    for p in parts:
        t = pq.read_table(p)
        if not traces:
            t = t.drop_columns([c for c in t.column_names if c.startswith("trace_")])
        tables.append(t)
    if not tables:
        raise MonteCarloError(f"{out}: no results (runs/part-*.parquet)")
    t = pa.concat_tables(tables)
    t = t.sort_by("run_id")
    ids = t.column("run_id").to_numpy()
    if len(np.unique(ids)) != len(ids):
        raise MonteCarloError(f"{out}: duplicated run ids in runs/")
    return t


def versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": sys.version.split()[0]}
    for m in (
        "flexrocket",
        "numpy",
        "scipy",
        "gymnasium",
        "numba",
        "dask",
        "distributed",
        "pyarrow",
    ):
        try:
            out[m] = version(m)
        except PackageNotFoundError:
            out[m] = "not installed"
    return out


def check_resume(out: Path, job: Mapping[str, Any]) -> None:
    cfg = out / "config.yaml"
    if not cfg.is_file():
        raise MonteCarloError(f"{out}: --resume: no config.yaml of a campaign here")
    old = yaml.safe_load(cfg.read_text())
    for k in ("campaign", "dispersion", "env_kwargs", "controller"):
        if old.get(k) != json.loads(json.dumps(job[k])):
            a, b = old.get(k) or {}, job[k]
            diff = (
                sorted(x for x in set(a) | set(b) if a.get(x) != b.get(x))
                if isinstance(a, dict) and isinstance(b, dict)
                else []
            )
            raise MonteCarloError(
                f"{out}: --resume: the campaign differs from the one there ({k}: {diff}); "
                "resume with the same arguments, or use another --out"
            )
