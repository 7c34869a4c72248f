"""A run directory that changes as one unit (issue 18).

``slungload run --out DIR`` writes the whole run into a fresh hidden sibling,
``.DIR.new-PID``, and swaps it in at the end: until then ``DIR`` holds the previous run
whole, after it the new one; a kill at any moment leaves one of the two, never a mix.
The swap is one ``renameat2(RENAME_EXCHANGE)`` on Linux (atomic); elsewhere two renames,
with the previous run kept as ``.DIR.old-PID`` in between and put back by the next start
if a kill fell between them.

A lock (``flock`` on ``.DIR.lock`` beside it, released by the kernel however the
process ends) refuses a second writer in one line; Monte Carlo studies take the same
lock on their directory. A fresh directory holds no links, so none is ever followed;
the old run is removed with its links, not through them. Leftovers of a killed writer
(its staging directory, the temporary files of atomic writes) go at the next start.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import shutil
from collections.abc import Iterable
from pathlib import Path

#: the entries a run directory holds (older runs too); anything else is the user's
RUN_ENTRIES = frozenset(
    {"mission.toml", "metrics.json", "timeseries.csv", "figures", "flight.mp4", "flight.gif",
     "flight.html"}
)  # fmt: skip
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _sibling(out: Path, kind: str) -> Path:
    return out.parent / f".{out.name}.{kind}"


def lock_path(out: Path) -> Path:
    """The lock file of directory ``out`` (beside it: the directory itself is swapped).

    Parameters
    ----------
    out : pathlib.Path
        The run directory.

    Returns
    -------
    pathlib.Path
        The path of its lock file, a sibling of ``out``.
    """
    return _sibling(out, "lock")


class DirectoryLock:
    """An exclusive ``flock`` on :func:`lock_path` of a directory, held until
    :meth:`release` or the process's end (the kernel drops it on a kill)."""

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self._fd: int | None = None

    def acquire(self) -> str | None:
        """Take the lock; the one-line reason if another process holds it, else None."""
        import fcntl

        path = lock_path(self.out)
        path.parent.mkdir(parents=True, exist_ok=True)
        # O_NOFOLLOW: a link planted as the lock file is refused, not written through
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            return (
                f"{self.out} is being written by another slungload process (pid {holder}):"
                " wait for it to finish, or choose another --out"
            )
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self._fd = fd
        return None

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # (the file stays: removing it would race a new holder)
            self._fd = None


def _exchange(a: Path, b: Path) -> bool:
    """Swap two existing paths atomically (Linux ``renameat2``); False where the system
    or the file system cannot."""
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    r = fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if r == 0:
        return True
    err = ctypes.get_errno()
    if err in (22, 38, 95):  # EINVAL, ENOSYS, EOPNOTSUPP: not supported here
        return False
    raise OSError(err, os.strerror(err), str(a))


#: the names of the figures in ``figures/`` (analysis.figures.FIGURE_FILES; tested)
FIGURE_NAME = re.compile(r"fig\d\d_[A-Za-z0-9_]+\.png")


def foreign_entries(out: Path) -> list[str]:
    """The entries of an existing directory ``out`` that no run writes.

    These are the entries of ``out`` (and of its ``figures/``) that are the user's, which
    replacing the directory would lose.

    Parameters
    ----------
    out : pathlib.Path
        The run directory; need not exist.

    Returns
    -------
    list of str
        The foreign entries' names, sorted (``figures/NAME`` for those in ``figures/``,
        ``"figures (a link)"`` if ``figures`` is a symbolic link); empty if ``out`` is not
        a directory.
    """
    if not out.is_dir():
        return []
    found = [
        e.name for e in out.iterdir() if e.name not in RUN_ENTRIES and not _is_leftover(e.name)
    ]
    figs = out / "figures"
    if figs.is_dir() and not figs.is_symlink():
        found += [
            f"figures/{e.name}"
            for e in figs.iterdir()
            if not FIGURE_NAME.fullmatch(e.name) and not _is_leftover(e.name)
        ]
    elif figs.is_symlink():
        found.append("figures (a link)")
    return sorted(found)


def _is_leftover(name: str) -> bool:
    """A temporary file of an atomic write (``.NAME.XXXX.tmp.SUFFIX``) of a killed run."""
    return name.startswith(".") and ".tmp" in name


class RunDirectory:
    """The output directory of one run: locked at :meth:`open`, written in
    :meth:`stage`, swapped in by :meth:`commit`, cleaned up by :meth:`close`."""

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.lock = DirectoryLock(self.out)
        self.staging: Path | None = None
        self.committed = False

    def open(self) -> str | None:
        """Lock the directory, put back a previous run a kill left aside, remove the
        leftovers of killed writers; the one-line reason it cannot be written, else
        None. Call before any work."""
        if msg := self.lock.acquire():
            return msg
        self._recover()
        if foreign := foreign_entries(self.out):
            self.lock.release()
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            return (
                f"{self.out} holds files that no run writes ({shown}); a run replaces the"
                " whole directory: move them, or choose a new or empty --out"
            )
        return None

    def _recover(self) -> None:
        parent = self.out.parent
        if not parent.is_dir():
            return
        prefix = f".{self.out.name}."
        for e in parent.iterdir():
            if not e.name.startswith(prefix) or e.name == lock_path(self.out).name:
                continue
            kind = e.name[len(prefix) :]
            if kind.startswith("old-") and not self.out.exists() and e.is_dir():
                os.rename(e, self.out)  # a kill between the two renames: the previous run
            elif kind.startswith(("new-", "old-")) and e.is_dir() and not e.is_symlink():
                shutil.rmtree(e, ignore_errors=True)
        if self.out.is_dir():
            for e in self.out.iterdir():
                if _is_leftover(e.name) and e.is_file():
                    with contextlib.suppress(OSError):
                        e.unlink()

    def stage(self, subdirs: Iterable[str] = ()) -> Path:
        """A fresh, empty staging directory (with ``subdirs``) to write the run into."""
        self.staging = _sibling(self.out, f"new-{os.getpid()}")
        if self.staging.exists():
            shutil.rmtree(self.staging)
        self.staging.mkdir(parents=True)
        for s in subdirs:
            (self.staging / s).mkdir()
        return self.staging

    def commit(self) -> Path:
        """Swap the staged run in for the previous one, as one rename; returns ``out``."""
        assert self.staging is not None, "stage() first"
        if not self.out.exists():
            os.rename(self.staging, self.out)
        elif _exchange(self.staging, self.out):
            shutil.rmtree(self.staging)  # now the previous run
        else:
            old = _sibling(self.out, f"old-{os.getpid()}")
            os.rename(self.out, old)
            os.rename(self.staging, self.out)
            shutil.rmtree(old)
        self.staging = None
        self.committed = True
        return self.out

    def close(self) -> None:
        """Remove an uncommitted staging directory and release the lock."""
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None
        self.lock.release()
