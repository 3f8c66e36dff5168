"""Training checkpoints on disk: written atomically, each with a manifest, verified on resume.

A checkpoint of a run at ``N`` env steps is, in ``RUN/checkpoints/`` (SB3's
``CheckpointCallback`` names)::

    rl_model_N_steps.zip                     the model (SB3 zip)
    rl_model_vecnormalize_N_steps.pkl        its VecNormalize statistics (if normalised)
    rl_model_replay_buffer_N_steps.pkl       the replay buffer (off-policy algorithms)
    rl_model_N_steps.json                    the manifest: bytes and sha256 of each file

Each file is written to a temporary name in the same folder and renamed into place
(``os.replace``), and the manifest is written last, so a checkpoint with a manifest is
complete: a kill in the middle of a save leaves only a ``.*.tmp`` file (removed by the next
resume) and the previous checkpoints.  :func:`newest_intact` walks the checkpoints newest
first and returns the first that verifies (manifest hashes, the zip's CRCs and members, the
companion files present), reporting each one it skips; a checkpoint without a manifest (older
runs) is checked by its zip and companions alone.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from flexrocket_env.atomic import default_file_mode, write_atomic

__all__ = [
    "checkpoint_files",
    "checkpoints",
    "PREFIX",
    "newest_intact",
    "remove_temporaries",
    "save_atomic",
    "save_checkpoint",
    "step_checkpoint",
    "verify_checkpoint",
]

PREFIX = "rl_model"
MANIFEST_FORMAT = "flexrocket-checkpoint"
#: members every SB3 model zip has (``stable_baselines3.common.save_util.save_to_zip_file``)
ZIP_MEMBERS = ("data", "policy.pth")


def checkpoint_files(steps: int) -> dict[str, str]:
    """File names of the checkpoint at ``steps``: model, vecnormalize, replay_buffer, manifest."""
    return {
        "model": f"{PREFIX}_{steps}_steps.zip",
        "vecnormalize": f"{PREFIX}_vecnormalize_{steps}_steps.pkl",
        "replay_buffer": f"{PREFIX}_replay_buffer_{steps}_steps.pkl",
        "manifest": f"{PREFIX}_{steps}_steps.json",
    }


def save_atomic(path: str | Path, save: Callable[[Path], Any]) -> Path:
    """``save(tmp)`` to a temporary file beside ``path``, flushed to disk, then renamed.

    ``save`` gets a path ending in ``.tmp`` (SB3 adds no suffix to it).  On any error the
    temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        save(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def save_checkpoint(model: Any, run: str | Path) -> Path:
    """Checkpoint ``model`` now (model, VecNormalize, replay buffer, then the manifest)."""
    d = Path(run) / "checkpoints"
    n = int(model.num_timesteps)
    names = checkpoint_files(n)
    written = [save_atomic(d / names["model"], model.save)]
    vn = model.get_vec_normalize_env()
    if vn is not None:
        written.append(save_atomic(d / names["vecnormalize"], lambda p: vn.save(str(p))))
    if getattr(model, "replay_buffer", None) is not None:
        written.append(save_atomic(d / names["replay_buffer"], model.save_replay_buffer))
    manifest = {
        "format": MANIFEST_FORMAT,
        "version": 1,
        "steps": n,
        "files": {p.name: {"bytes": p.stat().st_size, "sha256": _sha256(p)} for p in written},
    }
    write_atomic(d / names["manifest"], json.dumps(manifest, indent=1) + "\n")
    return written[0]


def step_checkpoint(run: str | Path, every: int) -> Any:
    """An SB3 callback checkpointing (atomically) every ``every`` env steps of the whole run.

    Replaces SB3's ``CheckpointCallback``, which writes in place and counts calls of one
    ``learn()`` (a resume or a curriculum stage starts a new one).
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class StepCheckpoint(BaseCallback):
        """Checkpoint at each multiple of ``every`` env steps (:func:`save_checkpoint`)."""

        def _init_callback(self) -> None:
            self._k = self.model.num_timesteps // every

        def _on_step(self) -> bool:
            k = self.num_timesteps // every
            if k > self._k:
                self._k = k
                save_checkpoint(self.model, run)
            return True

    return StepCheckpoint()


def verify_checkpoint(
    model_zip: Path, need_vecnormalize: bool, need_replay_buffer: bool
) -> str | None:
    """None if the checkpoint of ``model_zip`` is intact, else what is wrong (one phrase)."""
    m = re.fullmatch(rf"{PREFIX}_(\d+)_steps", model_zip.stem)
    if m is None:
        return "not a checkpoint name"
    names = checkpoint_files(int(m.group(1)))
    d = model_zip.parent
    need = [names["model"]]
    need += [names["vecnormalize"]] if need_vecnormalize else []
    need += [names["replay_buffer"]] if need_replay_buffer else []
    for name in need:
        if not (d / name).is_file():
            return f"{name} is missing"
    man_path = d / names["manifest"]
    if man_path.is_file():
        try:
            files = json.loads(man_path.read_text())["files"]
            entries = [(str(k), int(v["bytes"]), str(v["sha256"])) for k, v in files.items()]
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return f"{man_path.name} is not a checkpoint manifest"
        for name, size, digest in entries:
            p = d / name
            if not p.is_file():
                return f"{name} is missing"
            if p.stat().st_size != size:
                return f"{name} is {p.stat().st_size} bytes, its manifest says {size} (truncated?)"
            if _sha256(p) != digest:
                return f"{name}: sha256 differs from its manifest (edited or corrupt)"
    try:
        with zipfile.ZipFile(model_zip) as z:
            bad = z.testzip()
            members = set(z.namelist())
    except (OSError, zipfile.BadZipFile, EOFError) as e:
        return f"{model_zip.name} is truncated or not a zip ({e})"
    if bad is not None:
        return f"{model_zip.name}: member {bad} fails its CRC check"
    missing = [x for x in ZIP_MEMBERS if x not in members]
    if missing:
        return f"{model_zip.name} lacks {', '.join(missing)} (not an SB3 model)"
    return None


def checkpoints(run: str | Path) -> list[tuple[Path, int]]:
    """(model .zip, steps) of every checkpoint of a run, newest first."""
    found = []
    for p in (Path(run) / "checkpoints").glob(f"{PREFIX}_*_steps.zip"):
        m = re.fullmatch(rf"{PREFIX}_(\d+)_steps", p.stem)
        if m:
            found.append((p, int(m.group(1))))
    return sorted(found, key=lambda x: -x[1])


def newest_intact(
    run: str | Path,
    need_vecnormalize: bool,
    need_replay_buffer: bool,
    log: Callable[[str], None] = lambda m: print(m, file=sys.stderr),
) -> tuple[tuple[Path, int] | None, list[str]]:
    """(the newest checkpoint that verifies or None, one line per checkpoint skipped)."""
    skipped = []
    for path, steps in checkpoints(run):
        why = verify_checkpoint(path, need_vecnormalize, need_replay_buffer)
        if why is None:
            return (path, steps), skipped
        line = f"checkpoint {path.name}: {why}; skipped"
        skipped.append(line)
        log(line)
    return None, skipped


def remove_temporaries(run: str | Path) -> None:
    """Remove the temporary files a save killed half-way left in ``RUN/checkpoints``."""
    for p in (Path(run) / "checkpoints").glob(f".{PREFIX}_*.tmp"):
        p.unlink(missing_ok=True)
