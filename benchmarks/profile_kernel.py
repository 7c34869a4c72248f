"""Profile: where the compiled kernel's time goes, by compiled function (prints figures).

python benchmarks/profile_kernel.py [--model os4] [--horizon 1.0] [--seconds 8]

A child process flies the paper's mission (best gains for the model, cut at
``--horizon`` seconds, the rollouts of bench_all's batches) again and again. ``perf``
samples it on the CPU clock (a software event: it works on virtual machines without
hardware counters), and ``gdb``, attached to the child, names the compiled function
each sampled address belongs to: numba's JIT registers its code with gdb's JIT
interface, while perf alone sees one anonymous block. The table gives the share of
all samples per function. A function inlined into its caller (``forceinline``, see
slungload._jit) is counted in the caller.

Needs ``perf`` and ``gdb`` on the PATH and the right to attach to a child process
(root, or ``kernel.perf_event_paranoid`` <= 2 and ``kernel.yama.ptrace_scope`` = 0: gdb
attaches to a process it did not start).
"""

from __future__ import annotations

import argparse
import collections
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = """
import sys, time
sys.path.insert(0, sys.argv[3])
from bench_all import mission_for
from slungload.simulation import kernel as kn
from slungload.simulation.mission import kernel_args, pack
model, horizon = sys.argv[1], float(sys.argv[2])
m = mission_for(model)
if horizon > 0:
    m = m.with_updates({"integration.stop_time": horizon})
a = pack(m, model)
kn.simulate(*kernel_args(m, a))  # compiled or loaded from the cache
print("ready", flush=True)
deadline = time.monotonic() + float(sys.argv[4])  # ends even if its parent dies first
while time.monotonic() < deadline:
    kn.simulate(*kernel_args(m, a))
"""

# gdb's Python: the symbol of every address in the file given, one line each
GDB_SCRIPT = """python
import json
for a in json.load(open({path!r})):
    try:
        s = gdb.execute('info symbol 0x' + a, to_string=True).strip()
    except gdb.error:
        s = '?'
    print('@@' + a + ' ' + s)
end
"""


def _need(tool: str) -> str:
    path = shutil.which(tool)
    if path is None:
        sys.exit(f"{tool}: not found on the PATH (this profile needs perf and gdb)")
    return path


def function_of(symbol: str) -> str:
    """The compiled function's qualified name in gdb's ``info symbol`` answer, e.g.
    ``slungload::models::plant::rhs_into[abi:v71]... + 2907 in section .ltext`` ->
    ``slungload.models.plant.rhs_into``; other code keeps its first word."""
    m = re.match(r"(?:cpython::)?([\w:]+?)\[abi", symbol)
    if m:
        return m.group(1).replace("::", ".")
    return symbol.split(" ")[0] if symbol else "?"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="os4", choices=["os4", "design"])
    ap.add_argument("--horizon", type=float, default=1.0, help="rollout (s); 0: whole mission")
    ap.add_argument("--seconds", type=float, default=8.0, help="sampling time (s)")
    ap.add_argument("--frequency", type=int, default=8000, help="samples per second")
    ap.add_argument("--top", type=int, default=20, help="rows of the table")
    args = ap.parse_args()
    if args.seconds <= 0 or args.frequency <= 0 or args.horizon < 0:
        sys.exit("--seconds and --frequency must be > 0, --horizon >= 0")
    perf, gdb = _need("perf"), _need("gdb")
    bench = str(Path(__file__).resolve().parent)
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, args.model, str(args.horizon), bench]
        + [str(args.seconds + 300.0)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        if child.stdout is None or child.stdout.readline().strip() != "ready":
            sys.exit("the child process did not start flying")
        time.sleep(0.5)  # past the first flights' page faults
        with tempfile.TemporaryDirectory() as tmp:
            data = Path(tmp) / "perf.data"
            rec = subprocess.run(
                [perf, "record", "-e", "cpu-clock", "-F", str(args.frequency)]
                + ["-p", str(child.pid), "-o", str(data), "--", "sleep", str(args.seconds)],
                capture_output=True,
                text=True,
            )
            if rec.returncode != 0 or not data.is_file():
                sys.exit(f"perf record failed:\n{rec.stderr[-2000:]}")
            script = subprocess.run(
                [perf, "script", "-i", str(data), "-F", "ip,dso"], capture_output=True, text=True
            ).stdout
            samples: collections.Counter[str] = collections.Counter()
            where: dict[str, str] = {}
            for line in script.splitlines():
                parts = line.split()
                if len(parts) >= 2:
                    samples[parts[0]] += 1
                    where[parts[0]] = parts[1]
            total = sum(samples.values())
            if total == 0:
                sys.exit("perf recorded no samples")
            # JIT code has no file of its own: perf files it under its /tmp/perf-PID.map
            jit = [a for a in samples if "perf-" in where[a] or "[unknown]" in where[a]]
            addr_file = Path(tmp) / "addresses.json"
            addr_file.write_text(json.dumps(jit))
            gdb_file = Path(tmp) / "symbols.gdb"
            gdb_file.write_text(GDB_SCRIPT.format(path=str(addr_file)))
            out = subprocess.run(
                [gdb, "-p", str(child.pid), "-batch", "-nx", "-x", str(gdb_file)],
                capture_output=True,
                text=True,
            ).stdout
    finally:
        child.kill()
        child.wait()
    if "@@" not in out:
        sys.exit(
            "gdb could not read the child's symbols (attaching needs root or "
            "kernel.yama.ptrace_scope = 0)"
        )
    by_function: collections.Counter[str] = collections.Counter()
    for line in out.splitlines():
        if line.startswith("@@"):
            addr, _, symbol = line[2:].partition(" ")
            by_function[function_of(symbol)] += samples[addr]
    named = sum(by_function.values())
    for a, n in samples.items():
        if a not in jit:
            by_function[f"(outside compiled code) {Path(where[a].strip('()')).name}"] += n
    what = f"{args.horizon:g} s rollouts" if args.horizon > 0 else "the whole mission"
    print(f"{args.model}, {what}: {total} samples in {args.seconds:g} s")
    print(f"compiled code: {100 * named / total:.1f} % of the samples")
    for name, n in by_function.most_common(args.top):
        print(f"  {100 * n / total:5.1f} %  {name}")


if __name__ == "__main__":
    main()
