"""Keep numba's on-disk cache in step with the whole package source.

numba invalidates a cached function only when *its own* file changes; a compiled
kernel that inlines a controller from another file would keep flying the old
controller after that file is edited. So the cache lives in a directory named after
a hash of every source file of the compiled core: any edit there selects a fresh cache.
This must run before any ``@njit(cache=True)`` function of the package is defined.

Each edit of the core leaves its directory behind (7-15 MB); a researcher changing a
controller makes dozens (this project's development left 900 MB in a week). Every
import marks the directory in use (a marker file, touched); the command line
(:func:`prune_stale`, at the start of every ``slungload`` command) removes the others
unused for ``STALE_DAYS`` and all beyond the ``MAX_KEEP`` most recently used, but the
``KEEP`` most recently used always stay (a second checkout used now and then keeps its
cache). Only directories this module made are touched: named ``slungload-`` and 16 hex
digits, holding its marker (or, made before the marker, numba's index files), so a
``$NUMBA_CACHE_DIR`` shared with other files loses nothing else.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import sys
import tempfile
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
    digest = source_hash(pkg)
    target = root / f"slungload-{digest}"
    if not _writable(target):
        # an unwritable cache and home (a locked-down account, a read-only container):
        # numba would find no place for any cached function and fail at import; the
        # temporary directory only costs a compile per boot
        uid = getattr(os, "getuid", lambda: 0)()
        target = Path(tempfile.gettempdir()) / f"slungload-numba-{uid}" / target.name
        _writable(target)
    numba.config.CACHE_DIR = str(target)
    _use_package_locator(pkg, digest)
    try:
        (target / MARKER).touch()  # in use now (see prune_stale)
    except OSError:  # a read-only or shared cache: numba copes, and so do we
        pass
    return target


def _writable(d: Path) -> bool:
    """Whether files can be made in directory ``d`` (made if need be)."""
    try:
        d.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=".probe-", dir=d)
        os.close(fd)
        os.unlink(name)
        return True
    except OSError:
        return False


def _use_package_locator(pkg: Path, digest: str) -> None:
    """Make numba find this package's cached functions by where they sit in the package
    and by its source hash, not by the absolute path and time of each file (numba's own
    locators): an editable install and a regular one of the same source, or a second
    checkout, then share one cache instead of compiling everything again (243 s)."""
    from numba.core import caching

    class PackageCacheLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            rel = Path(py_file).resolve().parent.relative_to(pkg)
            sub = "_".join(("slungload", *rel.parts))
            self._cache_path = os.path.join(numba.config.CACHE_DIR, sub)

        def get_cache_path(self):
            return self._cache_path

        def get_source_stamp(self):
            return ("slungload", digest)  # the directory is already this source's

        @classmethod
        def from_function(cls, py_func, py_file):
            try:
                Path(py_file).resolve().relative_to(pkg)
            except (ValueError, OSError):
                return None  # not this package's: numba's own locators
            if not numba.config.CACHE_DIR:
                return None
            return super().from_function(py_func, py_file)

    classes = caching.CacheImpl._locator_classes
    classes[:] = [c for c in classes if c.__name__ != "PackageCacheLocator"]
    classes.insert(0, PackageCacheLocator)


#: the file that marks a directory as one of these caches; its time is the last use
MARKER = ".slungload-numba-cache"
_NAME = re.compile(r"slungload-[0-9a-f]{16}")
#: caches unused for this long are removed (days) ...
STALE_DAYS = 14.0
#: ... except the newest this many (the one in use included) ...
KEEP = 3
#: ... and no more than this many are kept
MAX_KEEP = 10


def _last_use(d: Path) -> float | None:
    """When cache ``d`` was last used (its marker's time), or None if ``d`` is not one
    of these caches (an older cache without the marker counts if numba's index files
    are in it)."""
    if not (d.is_dir() and _NAME.fullmatch(d.name)):
        return None
    marker = d / MARKER
    if marker.is_file():
        return marker.stat().st_mtime
    if any(d.glob("*/*.nbi")):
        return d.stat().st_mtime
    return None


def prune_stale(
    root: Path | None = None, keep: Path | None = None, now: float | None = None
) -> list[Path]:
    """Remove the caches under ``root`` (default: the one of :data:`CACHE_DIR`) unused
    for ``STALE_DAYS`` days or beyond the ``MAX_KEEP`` most recently used, never ``keep``
    (default :data:`CACHE_DIR`) or the ``KEEP`` most recently used (``keep`` counted);
    returns those removed. Nothing but these caches is ever removed."""
    keep = CACHE_DIR if keep is None else keep
    root = keep.parent if root is None else root
    now = time.time() if now is None else now
    try:
        found = [(t, p) for p in root.iterdir() if p != keep and (t := _last_use(p)) is not None]
    except OSError:
        return []
    found.sort(key=lambda tp: tp[0], reverse=True)
    removed = []
    for i, (t, p) in enumerate(found[KEEP - 1 :], start=KEEP):  # ``keep`` is one of the KEEP
        if i >= MAX_KEEP or now - t > STALE_DAYS * 86400.0:
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed


def kernels_cached(cache_dir: Path | None = None) -> bool:
    """True if the compiled flight loop of this source, for this Python, is in the
    cache, so a flight starts in about a second; False before the first flight compiles
    it (a minute)."""
    d = CACHE_DIR if cache_dir is None else cache_dir
    # the package locator's layout: one subdirectory per package directory
    # (``slungload_simulation``), files ``<module>.<function>-<line>.py<XY>.nbi``
    sub = "slungload_simulation"
    py = f"py{sys.version_info.major}{sys.version_info.minor}"
    return any((d / sub).glob(f"kernel.fly_loop-*.{py}.nbi"))


def first_run_notice() -> str | None:
    """The line a command prints before its first flight when the kernels are still to
    be compiled (else None): otherwise a progress bar sits at t = 0 for a minute."""
    if kernels_cached():
        return None
    if not os.access(CACHE_DIR, os.W_OK):
        return (
            "compiling the simulation kernels, about 45 s on 2 cores: the cache "
            f"directory {CACHE_DIR} is not writable, so every run compiles them again "
            "(set NUMBA_CACHE_DIR to a writable directory)"
        )
    return (
        "compiling the simulation kernels: once per version of the package, about 45 s"
        f" on 2 cores (measured, docs/first-hour.md; cached in {CACHE_DIR})"
    )


CACHE_DIR = configure()
