"""Campaign results on disk: Parquet parts, their manifest, the folder lock, resume, reading.

A campaign folder holds::

    config.yaml       the resolved campaign (written before any flight)
    manifest.json     the campaign's config hash and, per finished part, its batch, row
                      count, size and sha256 (rewritten atomically after every part)
    runs/part-BBBBBB.parquet   one file per finished batch (temporary file, then rename)
    rejected/         parts that failed the manifest check, moved aside by --resume
    .lock             while a writer runs (:class:`flexrocket_env.folderlock.FolderLock`)

The manifest is the store's word: a part counts only if its size and sha256 equal the
manifest's and its Parquet footer holds the recorded row count.  ``--resume`` re-flies every
part that does not (truncated, edited, unlisted, missing), ``--replay`` and the summary refuse a
store that does not check out, naming the part.  The config hash (sha256 of the canonical JSON
of :data:`IDENTITY`) tells two campaigns apart: a folder holds one campaign.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from flexrocket_env.atomic import write_atomic
from flexrocket_env.folderlock import FolderBusyError, FolderLock

from .errors import MonteCarloError, require

__all__ = [
    "IDENTITY",
    "MANIFEST",
    "StoreCheck",
    "campaign_lock",
    "check_store",
    "config_hash",
    "done_batches",
    "load_campaign_config",
    "load_manifest",
    "read_results",
    "versions",
    "write_part",
]

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "flexrocket-montecarlo-manifest"
MANIFEST_VERSION = 1
#: the job entries that make a campaign (its config hash): what the runs depend on
IDENTITY = ("campaign", "dispersion", "env_kwargs", "controller")
#: files of a campaign that ``--force`` removes before a new campaign starts in the folder
RESULT_FILES = (
    "summary.json",
    "summary.md",
    "loads_hist.png",
    "envelope.png",
    "scatter.png",
)


def _part_name(b: int) -> str:
    return f"part-{b:06d}.parquet"


def _part_path(out: Path, b: int) -> Path:
    return out / "runs" / _part_name(b)


def _disk_parts(out: Path) -> dict[str, Path]:
    d = out / "runs"
    return {p.name: p for p in sorted(d.glob("part-??????.parquet"))} if d.is_dir() else {}


# -- the config hash and the manifest --------------------------------------------------------
def _canonical(obj: Any) -> Any:
    return json.loads(json.dumps(obj, sort_keys=True))


def config_hash(job: Mapping[str, Any]) -> str:
    """sha256 (hex) of the canonical JSON of the job's :data:`IDENTITY` entries.

    The same for the job in memory and for its ``config.yaml`` read back.
    """
    ident = {k: _canonical(job.get(k)) for k in IDENTITY}
    text = json.dumps(ident, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def campaign_lock(out: str | Path, command: str = "") -> FolderLock:
    """The writer's lock on a campaign folder; a busy folder raises :class:`MonteCarloError`."""
    return _Lock(out, f"--out {out}", command)


class _Lock(FolderLock):
    def acquire(self) -> None:
        try:
            super().acquire()
        except FolderBusyError as e:
            raise MonteCarloError(str(e)) from None


def new_manifest(job: Mapping[str, Any]) -> dict[str, Any]:
    """An empty manifest of the campaign ``job`` (no parts yet)."""
    c = job["campaign"]
    return {
        "format": MANIFEST_FORMAT,
        "version": MANIFEST_VERSION,
        "config_sha256": config_hash(job),
        "runs": int(c["runs"]),
        "batch_size": int(c["batch_size"]),
        "parts": {},
    }


def load_manifest(out: str | Path) -> dict[str, Any] | None:
    """``out/manifest.json`` checked for its layout, or None when there is none."""
    path = Path(out) / MANIFEST
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as e:
        raise MonteCarloError(f"{path}: cannot read ({e.strerror})") from None
    try:
        m = json.loads(raw.decode())
        ok = (
            isinstance(m, dict)
            and m.get("format") == MANIFEST_FORMAT
            and m.get("version") == MANIFEST_VERSION
            and isinstance(m.get("config_sha256"), str)
            and isinstance(m.get("parts"), dict)
            and all(
                isinstance(v, dict)
                and isinstance(v.get("batch"), int)
                and isinstance(v.get("rows"), int)
                and isinstance(v.get("bytes"), int)
                and isinstance(v.get("sha256"), str)
                and k == _part_name(v["batch"])
                for k, v in m["parts"].items()
            )
        )
    except (UnicodeDecodeError, ValueError):
        ok = False
    if not ok:
        raise MonteCarloError(
            f"{path}: not a flexrocket campaign manifest (format {MANIFEST_FORMAT} version "
            f"{MANIFEST_VERSION}); the store cannot be checked (--force discards it)"
        )
    return m


def write_manifest(out: Path, manifest: Mapping[str, Any]) -> None:
    """Write the manifest atomically (parts sorted by name)."""
    m = dict(manifest)
    m["parts"] = dict(sorted(m["parts"].items()))
    write_atomic(out / MANIFEST, json.dumps(m, indent=1, allow_nan=False) + "\n")


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass
class StoreCheck:
    """What :func:`check_store` found: the good batches and one line per bad part."""

    good: set[int] = field(default_factory=set)
    #: (part file name, batch or None, what is wrong)
    problems: list[tuple[str, int | None, str]] = field(default_factory=list)

    def lines(self) -> list[str]:
        """One line per bad part, naming it."""
        return [f"runs/{name}: {why}" for name, _, why in self.problems]


def check_store(out: str | Path, manifest: Mapping[str, Any]) -> StoreCheck:
    """Check every part against the manifest: size, sha256, the Parquet row count.

    A listed part that is missing, a different size, a different sha256 or whose footer does
    not hold the recorded rows is a problem, and so is a part file the manifest does not list.
    """
    import pyarrow.parquet as pq

    out = Path(out)
    res = StoreCheck()
    listed = manifest["parts"]
    on_disk = _disk_parts(out)
    runs, bs = int(manifest["runs"]), int(manifest["batch_size"])
    for name, e in sorted(listed.items()):
        b = e["batch"]
        want_rows = max(0, min(bs, runs - b * bs))
        p = on_disk.get(name)
        if p is None:
            res.problems.append((name, b, "listed in manifest.json but missing"))
            continue
        size = p.stat().st_size
        if size != e["bytes"]:
            res.problems.append(
                (name, b, f"{size} bytes, manifest.json says {e['bytes']} (truncated or edited)")
            )
            continue
        if _sha256_file(p) != e["sha256"]:
            res.problems.append((name, b, "sha256 differs from manifest.json (edited or corrupt)"))
            continue
        try:
            rows = pq.read_metadata(p).num_rows
        except Exception as ex:  # noqa: BLE001 - any reader error means a bad part
            res.problems.append((name, b, f"not a readable Parquet file ({type(ex).__name__})"))
            continue
        if rows != e["rows"] or rows != want_rows:
            res.problems.append(
                (name, b, f"{rows} rows, manifest.json says {e['rows']} (batch of {want_rows})")
            )
            continue
        res.good.add(b)
    for name in sorted(set(on_disk) - set(listed)):
        b = int(name[5:11])
        res.problems.append((name, b, "not listed in manifest.json (unverified)"))
    return res


def load_campaign_config(out: str | Path) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """(config.yaml, manifest or None) of a campaign folder, their config hashes checked."""
    out = Path(out)
    try:
        cfg = yaml.safe_load((out / "config.yaml").read_text())
    except OSError as e:
        raise MonteCarloError(f"{out}: no config.yaml of a campaign ({e.strerror})") from None
    except yaml.YAMLError:
        raise MonteCarloError(f"{out}/config.yaml: not valid YAML") from None
    if not isinstance(cfg, dict) or not all(k in cfg for k in IDENTITY):
        raise MonteCarloError(
            f"{out}/config.yaml: not the config of a campaign (needs {', '.join(IDENTITY)})"
        )
    man = load_manifest(out)
    if man is not None and man["config_sha256"] != config_hash(cfg):
        raise MonteCarloError(
            f"{out}: config.yaml does not match manifest.json (config hash "
            f"{config_hash(cfg)[:12]} != {man['config_sha256'][:12]}); edited, or another "
            "campaign's; the results cannot be trusted"
        )
    return cfg, man


# -- writing ---------------------------------------------------------------------------------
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


def write_part(
    out: Path, result: Mapping[str, Any], manifest: dict[str, Any] | None = None
) -> Path:
    """Write one finished batch atomically (:func:`flexrocket_env.atomic.write_atomic`).

    With ``manifest``: the part's entry (batch, rows, bytes, sha256) is added and the manifest
    rewritten atomically after the part is in place.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    b = int(result["batch"])
    buf = pa.BufferOutputStream()
    pq.write_table(_to_table(result["columns"]), buf)
    data = buf.getvalue().to_pybytes()
    path = write_atomic(_part_path(out, b), data)
    if manifest is not None:
        manifest["parts"][path.name] = {
            "batch": b,
            "rows": len(result["columns"]["run_id"]),
            "bytes": len(data),
            "sha256": hashlib.sha256(data).hexdigest(),
        }
        write_manifest(out, manifest)
    return path


def reject_parts(out: Path, check: StoreCheck, manifest: dict[str, Any]) -> None:
    """Report the bad parts, move them to ``out/rejected/`` and drop them from the manifest."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    for (name, b, _), line in zip(check.problems, check.lines()):
        print(f"{out}: {line}; re-flying batch {b}", file=sys.stderr)
        p = out / "runs" / name
        if p.is_file():
            dest = out / "rejected" / f"{name}.{stamp}"
            dest.parent.mkdir(exist_ok=True)
            os.replace(p, dest)
        manifest["parts"].pop(name, None)
    write_manifest(out, manifest)


def discard_store(out: Path) -> None:
    """Remove a campaign's results (``--force``): its parts, manifest and summary files."""
    for p in _disk_parts(out).values():
        p.unlink()
    for name in (MANIFEST, *RESULT_FILES):
        (out / name).unlink(missing_ok=True)


# -- reading ---------------------------------------------------------------------------------
def done_batches(out: Path) -> set[int]:
    """Batches the manifest lists whose part file is there (not hashed; see check_store)."""
    out = Path(out)
    try:
        man = load_manifest(out)
    except MonteCarloError:
        return set()
    if man is None:
        return set()
    on_disk = _disk_parts(out)
    return {e["batch"] for name, e in man["parts"].items() if name in on_disk}


def verified_parts(out: Path) -> list[Path]:
    """The parts of a campaign that check out against its manifest; raises on any problem."""
    require("pyarrow")
    out = Path(out)
    man = load_manifest(out)
    if man is None:
        if _disk_parts(out):
            raise MonteCarloError(
                f"{out}: no {MANIFEST} beside runs/ (the parts cannot be checked); "
                "re-fly them with --resume"
            )
        raise MonteCarloError(f"{out}: no results (runs/part-*.parquet)")
    check = check_store(out, man)
    if check.problems:
        lines = check.lines()
        more = f" (and {len(lines) - 1} more)" if len(lines) > 1 else ""
        raise MonteCarloError(
            f"{out}: {lines[0]}{more}; `flexrocket montecarlo ... --resume` with the "
            "campaign's arguments re-flies it"
        )
    return [_part_path(out, b) for b in sorted(check.good)]


def read_results(out: str | Path, traces: bool = False) -> Any:
    """All finished runs as one pyarrow Table sorted by run_id (traces only if asked).

    Every part is checked against the manifest first (:func:`check_store`); raises
    :class:`MonteCarloError` naming a bad part, or on duplicated run ids.
    """
    require("pyarrow")
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = verified_parts(Path(out))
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


def campaign_diff(old: Mapping[str, Any], job: Mapping[str, Any]) -> str:
    """Which identity entries (and keys in them) differ, e.g. ``campaign: ['runs']``."""
    for k in IDENTITY:
        a, b = _canonical(old.get(k)), _canonical(job[k])
        if a != b:
            keys = (
                sorted(x for x in set(a) | set(b) if a.get(x) != b.get(x))
                if isinstance(a, dict) and isinstance(b, dict)
                else []
            )
            return f"{k}: {keys}"
    return "none"
