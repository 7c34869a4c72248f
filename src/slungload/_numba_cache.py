"""Keep numba's on-disk cache in step with the whole package source.

numba invalidates a cached function only when *its own* file changes; a compiled
kernel that inlines a controller from another file would keep flying the old
controller after that file is edited. So the cache lives in a directory named after
a hash of every source file of the compiled core: any edit there selects a fresh cache.
This must run before any ``@njit(cache=True)`` function of the package is defined.
"""

from __future__ import annotations

import hashlib
import os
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
    return target


CACHE_DIR = configure()
