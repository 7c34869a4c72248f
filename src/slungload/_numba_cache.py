"""Keep numba's on-disk cache in step with the whole package source.

numba invalidates a cached function only when *its own* file changes; a compiled
kernel that inlines a controller from another file would keep flying the old
controller after that file is edited. So the cache lives in a directory named after
a hash of every source file of the compiled core: any edit there selects a fresh cache.
This must run before any ``@njit(cache=True)`` function of the package is defined.

Each edit of the core leaves its directory behind (7-15 MB); a researcher changing a
controller makes dozens (this project's development left 900 MB in a week). The
directory in use is touched at every import; of the others, those unused for
``STALE_DAYS`` and all beyond the ``MAX_KEEP`` most recently used are removed, but the
``KEEP`` most recently used always stay (a second checkout used now and then keeps its
cache).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import time
from pathlib import Path

import numba


def source_hash(package_dir: Path) -> str:
    """Hash of the compiled core: every module with ``njit`` code, and the array layouts
    they compile in as constants (shell modules may change without a recompile)."""
    h = hashlib.sha1()
    for p in sorted(package_dir.rglob("*.py")):
        text = p.read_bytes()
        if b"njit" in text or p.name == "layout.py":
            h.update(str(p.relative_to(package_dir)).encode())
            h.update(text)
    return h.hexdigest()[:16]


def configure() -> Path:
    """Point numba's cache at ``<base>/slungload-<hash>`` and return that directory.

    ``<base>`` is ``$NUMBA_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/slungload/numba``
    (``~/.cache`` by default).
    """
    pkg = Path(__file__).resolve().parent
    base = os.environ.get("NUMBA_CACHE_DIR")
    if base:
        root = Path(base)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        root = Path(xdg) / "slungload" / "numba"
    target = root / f"slungload-{source_hash(pkg)}"
    numba.config.CACHE_DIR = str(target)
    try:
        target.mkdir(parents=True, exist_ok=True)
        os.utime(target)  # in use now (see prune_stale)
        prune_stale(root, keep=target)
    except OSError:  # a read-only or shared cache: numba copes, and so do we
        pass
    return target


#: caches unused for this long are removed (days) ...
STALE_DAYS = 14.0
#: ... except the newest this many (the one in use included) ...
KEEP = 3
#: ... and no more than this many are kept
MAX_KEEP = 10


def prune_stale(root: Path, keep: Path, now: float | None = None) -> list[Path]:
    """Remove the ``slungload-*`` caches under ``root`` unused for ``STALE_DAYS`` days
    or beyond the ``MAX_KEEP`` most recently used, never ``keep`` or the ``KEEP`` most
    recently used (``keep`` counted); returns those removed."""
    now = time.time() if now is None else now
    dirs = sorted(
        (p for p in root.glob("slungload-*") if p.is_dir() and p != keep),
        key=lambda p: p.stat().st_mtime,
        reverse=True,
    )
    removed = []
    for i, p in enumerate(dirs[KEEP - 1 :], start=KEEP):  # ``keep`` is one of the KEEP
        if i >= MAX_KEEP or now - p.stat().st_mtime > STALE_DAYS * 86400.0:
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed


def kernels_cached(cache_dir: Path | None = None) -> bool:
    """True if the compiled flight loop of this source is in the cache, so a flight
    starts in about a second; False before the first flight compiles it (a minute)."""
    d = CACHE_DIR if cache_dir is None else cache_dir
    return any(d.rglob("kernel.fly_loop-*.nbi"))


def first_run_notice() -> str | None:
    """The line a command prints before its first flight when the kernels are still to
    be compiled (else None): otherwise a progress bar sits at t = 0 for a minute."""
    if kernels_cached():
        return None
    return (
        "compiling the simulation kernels: once per version of the package, about a "
        f"minute on 2 cores (cached in {CACHE_DIR})"
    )


CACHE_DIR = configure()
