"""What numba's cold compile costs per statement, here and in the kernel (prints figures).

python benchmarks/compile_cost.py [--model os4] [--sizes 100 300 1000] [--split 1 10 40]
                                  [--skip-mission]

Issue 4 asks for a cold first run (compilation included) under 15 s. This script
measures whether a different structure of the compiled code could get there:

1. **The mission.** A fresh process with an empty compile cache flies the paper's
   mission on ``--model`` and counts what numba compiled for it: functions,
   signatures, the Python statements and operations in their bodies (a function
   compiled for two signatures counts twice). Time per statement = cold wall time /
   statements.
2. **Generated code of the same kind.** For each size N in ``--sizes`` and each split K
   in ``--split``, a fresh process compiles N statements of scalar arithmetic on array
   elements (a branch with a square root every tenth statement, like the kernel's
   guards and norms) written as K functions of N/K statements, called in a loop by one
   top function, the way the kernel calls its pieces. If flat code (K = 1) compiled
   much faster per statement than split code, merging the kernel's functions would pay.

The generated code is drawn from a fixed seed (0), so every run compiles the same code.
Each child runs with its own empty cache; the times include numba's one-off start-up at
the first compiled call (about 0.5-1 s here).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap

MISSION_CHILD = """
import ast, inspect, json, resource, sys, textwrap, time
t0 = time.perf_counter()
from slungload import default_mission, fly
r = fly(default_mission(), model=sys.argv[1])
wall = time.perf_counter() - t0
ru = resource.getrusage(resource.RUSAGE_SELF)
from numba.core.dispatcher import Dispatcher
seen = {}
for mod in list(sys.modules.values()):
    if getattr(mod, "__name__", "").startswith("slungload"):
        for obj in vars(mod).values():
            if isinstance(obj, Dispatcher) and obj.py_func.__module__.startswith("slungload"):
                seen[(obj.py_func.__module__, obj.py_func.__qualname__)] = obj
OPS = (ast.BinOp, ast.Call, ast.Subscript, ast.Compare, ast.UnaryOp, ast.BoolOp)
funcs = sigs = stmts = ops = 0
for d in seen.values():
    n = len(d.overloads)
    if n:
        tree = ast.parse(textwrap.dedent(inspect.getsource(d.py_func)))
        funcs += 1
        sigs += n
        stmts += n * (sum(isinstance(x, ast.stmt) for x in ast.walk(tree)) - 1)
        ops += n * sum(isinstance(x, OPS) for x in ast.walk(tree))
print(json.dumps({"wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime, "status": r.status,
                  "functions": funcs, "signatures": sigs, "statements": stmts, "operations": ops}))
"""

SYNTH_CHILD = """
import json, resource, sys, time
import numpy as np
src = sys.stdin.read()
t0 = time.perf_counter()
import numba
ns = {"np": np, "numba": numba}
exec(src, ns)
x = np.linspace(0.5, 1.5, 64)
P = np.full(32, 0.1)
ns["top"](x, P, 1)  # compiles everything
wall = time.perf_counter() - t0
x = np.linspace(0.5, 1.5, 64)
t1 = time.perf_counter()
ns["top"](x, P, 2000)
run_ns = (time.perf_counter() - t1) / 2000 * 1e9
ru = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime, "run_ns": run_ns}))
"""


def generated_source(n: int, k: int, seed: int = 0) -> str:
    """``n`` statements in ``k`` njit functions ``f0 .. f{k-1}`` and a ``top(x, P, reps)``
    that calls them in turn ``reps`` times. x: 64 floats, P: 32 floats."""
    import random

    rng = random.Random(seed)
    per = max(1, n // k)
    lines: list[str] = []
    for j in range(k):
        lines += ["@numba.njit", f"def f{j}(x, P):"]
        for i in range(per):
            a, b, c = rng.randrange(64), rng.randrange(64), rng.randrange(32)
            op = rng.choice("+-*")
            if i % 10 == 0:
                lines += [
                    f"    if x[{a}] > P[{c}]:",
                    f"        x[{b}] = np.sqrt(abs(x[{a}])) {op} P[{c}]",
                    "    else:",
                    f"        x[{b}] = x[{a}] / (1.0 + P[{c}] * P[{c}])",
                ]
            else:
                lines.append(f"    x[{b}] = x[{a}] {op} P[{c}] * x[{(a + b) % 64}]")
    lines += ["@numba.njit", "def top(x, P, reps):", "    for _ in range(reps):"]
    lines += [f"        f{j}(x, P)" for j in range(k)]
    lines.append("    return x[0]")
    return "\n".join(lines) + "\n"


def _child(code: str, args: list[str], stdin: str = "") -> dict:
    with tempfile.TemporaryDirectory(prefix="slungload-cold-") as cache:
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        env["XDG_CACHE_HOME"] = cache  # an empty compile cache: a cold first run
        r = subprocess.run(
            [sys.executable, "-c", code, *args],
            input=stdin,
            capture_output=True,
            text=True,
            env=env,
            timeout=1800,
        )
    if r.returncode != 0:
        raise SystemExit(f"child failed:\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def _positive(values: list[int], name: str) -> None:
    bad = [v for v in values if v < 1]
    if bad:
        raise SystemExit(f"{name}: must be whole numbers >= 1, got {bad}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="os4", choices=["design", "slow", "os4"])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 300, 1000])
    ap.add_argument("--split", type=int, nargs="+", default=[1, 10, 40])
    ap.add_argument("--skip-mission", action="store_true", help="only the generated code")
    a = ap.parse_args()
    _positive(a.sizes, "--sizes")
    _positive(a.split, "--split")
    if not a.skip_mission:
        m = _child(MISSION_CHILD, [a.model])
        print(
            f"mission on {a.model}, cold: {m['wall_s']:.1f} s wall, {m['cpu_s']:.1f} s CPU "
            f"({m['status']}); compiled {m['functions']} functions, {m['signatures']} "
            f"signatures, {m['statements']} statements, {m['operations']} operations: "
            f"{1e3 * m['wall_s'] / m['statements']:.1f} ms a statement"
        )
    print("generated code: statements  functions  cold compile (wall / CPU)  per statement  run")
    for n in a.sizes:
        for k in a.split:
            if k > n:
                continue
            src = generated_source(n, k)
            r = _child(SYNTH_CHILD, [], stdin=src)
            stmts = (n // k) * k
            print(
                f"                {stmts:10d} {k:10d}  {r['wall_s']:9.1f} s / {r['cpu_s']:5.1f} s"
                f"  {1e3 * r['wall_s'] / stmts:9.1f} ms  {r['run_ns']:6.0f} ns"
            )
    if not a.skip_mission:
        most = int(15.0 * m["statements"] / m["wall_s"])
        text = (
            f"At the mission's cost per statement, a cold first run under 15 s would need a "
            f"compiled core of at most {most} statements; it compiles {m['statements']}."
        )
        print(textwrap.fill(text, 88))


if __name__ == "__main__":
    main()
