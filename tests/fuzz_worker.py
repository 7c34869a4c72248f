"""Run fuzz cases through the ``slungload`` command in one process, each under a time
cap, the whole under a memory cap (tests/test_fuzz.py starts it).

Usage: ``python fuzz_worker.py CASES.json RESULTS.json MEMORY_BYTES TIME_S``. Each case
is ``{"name", "argv"}``; each result ``{"name", "code", "stderr", "seconds"}`` with code
the command's exit status, ``"timeout"`` or ``"memory"``.
"""

from __future__ import annotations

import io
import json
import resource
import signal
import sys
import time
from contextlib import redirect_stderr, redirect_stdout


class CaseTimeout(BaseException):
    """The case's time cap passed (not an Exception: the command must not catch it)."""


def _alarm(signum: int, frame: object) -> None:
    raise CaseTimeout


def main() -> None:
    cases_file, results_file, mem, cap = sys.argv[1:5]
    resource.setrlimit(resource.RLIMIT_AS, (int(mem), int(mem)))
    signal.signal(signal.SIGALRM, _alarm)
    from slungload import cli

    results = []
    for case in json.loads(open(cases_file, encoding="utf-8").read()):
        err, out = io.StringIO(), io.StringIO()
        sys.argv = ["slungload", *case["argv"]]
        t0 = time.monotonic()
        signal.alarm(int(cap))
        try:
            with redirect_stderr(err), redirect_stdout(out):
                cli.main()
            code: object = 0
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        except CaseTimeout:
            code = "timeout"
        except MemoryError:
            code = "memory"
        finally:
            signal.alarm(0)
        results.append(
            {
                "name": case["name"],
                "code": code,
                "stderr": err.getvalue(),
                "seconds": time.monotonic() - t0,
            }
        )
    with open(results_file, "w", encoding="utf-8") as fh:
        json.dump(results, fh)


if __name__ == "__main__":
    main()
