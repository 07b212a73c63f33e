"""The forecast service's grids on disk: a process that asks for a forecast reuses the grid an
earlier process computed for the same sources, instead of reading the EPW (pvlib's reader)
and computing a year of solar geometry again.

One ``.npz`` file per grid (the columns as float64/bool arrays, bit-exact, and a JSON header
with the grid's start, step and the price source's coverage), named by a SHA-256 of the setup
key and of every source file's path and content: a file that changes is a new key. The folder is ``$SEMANTIC_MPC_CACHE_DIR`` (``off`` disables the cache), else
``$XDG_CACHE_HOME/semantic-mpc``, else ``~/.cache/semantic-mpc``, sub-folder ``forecasts``;
at most :data:`MAX_FILES` grids are kept (the least recently written go first). Writes are
atomic (a temporary file renamed); a cache that cannot be read or written is skipped with a
log line — it never changes a forecast.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["MAX_FILES", "cache_dir", "file_stamp", "load", "save"]

log = logging.getLogger(__name__)

#: bump when the grid's content or layout changes: older files are then never read
FORMAT = 1
MAX_FILES = 32


def cache_dir() -> Path | None:
    """The folder of the cached grids (None: the cache is off)."""
    env = os.environ.get("SEMANTIC_MPC_CACHE_DIR")
    if env is not None:
        if env.strip().lower() in ("", "off", "0", "none"):
            return None
        return Path(env) / "forecasts"
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "semantic-mpc" / "forecasts"


def file_stamp(path: Path) -> list[Any]:
    """What identifies a source file for the cache: its path and the SHA-256 of its content
    (a few milliseconds for an EPW; a modification time can miss a quick rewrite)."""
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return [str(path), None]
    return [str(path.resolve()), digest]


def key_digest(parts: Any) -> str:
    text = json.dumps([FORMAT, parts], sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:40]


def load(digest: str) -> tuple[dict[str, Any], dict[str, np.ndarray]] | None:
    """The header and columns cached under ``digest`` (None when absent or unreadable)."""
    folder = cache_dir()
    if folder is None:
        return None
    path = folder / f"{digest}.npz"
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            header = json.loads(str(z["__header__"]))
            cols = {k: z[k] for k in z.files if k != "__header__"}
    except (OSError, ValueError, KeyError) as exc:
        log.warning("forecast cache %s unreadable (%s); computing the grid", path, exc)
        return None
    if header.get("format") != FORMAT:
        return None
    return header, cols


def save(digest: str, header: dict[str, Any], columns: dict[str, np.ndarray]) -> None:
    """Write a grid (atomically); failures are logged, never raised."""
    folder = cache_dir()
    if folder is None:
        return
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{digest}.", suffix=".npz", dir=folder)
        try:
            with os.fdopen(fd, "wb") as f:
                arrays: dict[str, Any] = {"__header__": np.array(json.dumps(
                    {**header, "format": FORMAT})), **columns}
                np.savez(f, **arrays)
            os.replace(tmp, folder / f"{digest}.npz")
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        files = sorted(folder.glob("*.npz"), key=lambda p: p.stat().st_mtime_ns)
        for old in files[:-MAX_FILES]:
            old.unlink(missing_ok=True)
    except OSError as exc:
        log.warning("forecast cache: cannot write to %s (%s)", folder, exc)
