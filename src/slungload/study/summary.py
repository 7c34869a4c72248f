"""A study's summary: success rate with its Wilson interval, error percentiles per
status, ``summary.md`` and the tables (CSV, Parquet)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from slungload.study.runs import (
    COLUMNS,
    ERROR_LABELS,
    Study,
)
from slungload.study.uncertainties import (
    INPUT_KEYS,
    INPUT_UNITS,
)


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate ``k / n`` (scipy's ``binomtest``).

    Parameters
    ----------
    k : int
        Number of successes.
    n : int
        Number of runs.
    confidence : float, optional
        The confidence level. Default: 0.95.

    Returns
    -------
    tuple of (float, float)
        The interval's low and high ends (rates, 0 .. 1).
    """
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


PERCENTILES = (50, 90, 95, 99)


def _percentiles(values: Iterable[Any]) -> dict[str, float | int | None]:
    a = np.array([v for v in values if v is not None and math.isfinite(v)], float)
    if a.size == 0:
        return {"runs": 0, **{f"p{p}": None for p in PERCENTILES}, "max": None}
    out: dict[str, float | int | None] = {"runs": int(a.size)}
    for p in PERCENTILES:
        out[f"p{p}"] = float(np.percentile(a, p))
    out["max"] = float(a.max())
    return out


def summarise(rows: Sequence[dict[str, Any]], study: Study) -> dict[str, Any]:
    """Summarise a study's rows: success rate, statuses, errors, sensitivities.

    Parameters
    ----------
    rows : sequence of dict
        The study's rows (as :func:`run_study` returns them).
    study : Study
        The study the rows belong to.

    Returns
    -------
    dict
        Success rate (Wilson 95 % interval), status counts, error percentiles (m), and
        each varied input's rank correlation with the final load error (failures ranked
        worst), with the success rate in each quarter of its range: where the controller
        breaks.
    """
    from scipy.stats import spearmanr

    n = len(rows)
    k = sum(1 for r in rows if r["success"])
    lo, hi = wilson_interval(k, n)
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    errors = {key: _percentiles(r[key] for r in rows) for key in ERROR_LABELS}
    # failures rank above every success
    fe = np.array(
        [
            r["transport_final_load_error_m"]
            if r["success"] and r["transport_final_load_error_m"] is not None
            else np.inf
            for r in rows
        ],
        float,
    )
    big = np.nanmax(np.where(np.isfinite(fe), fe, np.nan)) if np.isfinite(fe).any() else 1.0
    fe_rank = np.where(np.isfinite(fe), fe, 10.0 * big + 1.0)
    ok = np.array([bool(r["success"]) for r in rows])
    sensitivity: dict[str, Any] = {}
    for key in INPUT_KEYS:
        if key.endswith("_seed"):
            continue
        x = np.array([float(r[key]) for r in rows])
        if n < 4 or np.ptp(x) == 0.0:
            continue
        rho = spearmanr(x, fe_rank).statistic if np.ptp(fe_rank) > 0 else float("nan")
        edges = np.quantile(x, [0.0, 0.25, 0.5, 0.75, 1.0])
        bins = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, 3)
        quarters = []
        for b in range(4):
            sel = bins == b
            quarters.append(
                {
                    "from": float(edges[b]),
                    "to": float(edges[b + 1]),
                    "runs": int(sel.sum()),
                    "success_rate": float(ok[sel].mean()) if sel.any() else None,
                }
            )
        sensitivity[key] = {
            "unit": INPUT_UNITS[key],
            "spearman_vs_final_error": float(rho) if np.isfinite(rho) else None,
            "quarters": quarters,
        }
    order = sorted(
        range(n),
        key=lambda i: (
            rows[i]["success"],
            -(fe_rank[i]),
        ),
    )
    worst = [int(rows[i]["index"]) for i in order[: min(5, n)]]
    return {
        "model": study.model,
        "gain_set": study.gain_set,
        "seed": study.seed,
        "runs": n,
        "successes": k,
        "success_rate": k / n if n else None,
        "success_rate_ci95": [lo, hi],
        "success_rule": (
            "status ok, arrived on time, final load error < "
            f"{study.mission.montecarlo.success_final_error} m"
        ),
        "statuses": statuses,
        "errors_m": errors,
        "sensitivity": sensitivity,
        "worst_runs": worst,
    }


def summary_markdown(s: dict[str, Any]) -> str:
    """The summary as a short Markdown report.

    Parameters
    ----------
    s : dict
        The summary of :func:`summarise`.

    Returns
    -------
    str
        The report (errors in mm).
    """
    lo, hi = s["success_rate_ci95"]
    lines = [
        f"# Monte Carlo study: {s['runs']} runs, {s['model']} model, gains {s['gain_set']}, "
        f"seed {s['seed']}",
        "",
        f"Success: {s['successes']}/{s['runs']} = {100 * s['success_rate']:.1f} % "
        f"(95 % Wilson interval {100 * lo:.1f} .. {100 * hi:.1f} %); rule: {s['success_rule']}.",
        "",
        "Statuses: " + ", ".join(f"{k}: {v}" for k, v in sorted(s["statuses"].items())),
        "",
        "| error (mm) | runs | p50 | p90 | p95 | p99 | max |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, p in s["errors_m"].items():

        def mm(v: Any) -> str:
            return "-" if v is None else f"{1e3 * v:.3g}"

        lines.append(
            f"| {ERROR_LABELS.get(key, key)} | {p['runs']} | {mm(p['p50'])} | {mm(p['p90'])} | "
            f"{mm(p['p95'])} | {mm(p['p99'])} | {mm(p['max'])} |"
        )
    lines += [
        "",
        "Sensitivity (Spearman rank correlation of each input with the final load error,"
        " failures ranked worst; success rate by quarter of the input's range):",
        "",
        "| input | rho | success by quarter (low -> high) |",
        "|---|---|---|",
    ]
    items = sorted(
        s["sensitivity"].items(),
        key=lambda kv: -abs(kv[1]["spearman_vs_final_error"] or 0.0),
    )
    for key, v in items:
        rho = v["spearman_vs_final_error"]
        qs = " / ".join(
            "-" if q["success_rate"] is None else f"{100 * q['success_rate']:.0f} %"
            for q in v["quarters"]
        )
        unit = f" ({v['unit']})" if v["unit"] else ""
        rng = f"{v['quarters'][0]['from']:.3g} .. {v['quarters'][-1]['to']:.3g}{unit}"
        lines.append(f"| {key} [{rng}] | {'-' if rho is None else f'{rho:+.2f}'} | {qs} |")
    lines += ["", f"Worst runs (index): {', '.join(map(str, s['worst_runs']))}", ""]
    return "\n".join(lines)


def parquet_available() -> bool:
    """Whether pyarrow, which writes ``runs.parquet``, is installed.

    It comes with the ``parquet`` extra: ``pip install "slungload[parquet]"``.

    Returns
    -------
    bool
        Whether pyarrow can be imported.
    """
    import importlib.util

    try:
        return importlib.util.find_spec("pyarrow") is not None
    except (ImportError, ValueError):
        return False


def write_tables(rows: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """``runs.csv`` and, with pyarrow installed, ``runs.parquet``, each written atomically.

    Each has one row per run, :data:`COLUMNS`; pyarrow: :func:`parquet_available`. Without
    pyarrow an older ``runs.parquet`` in ``out`` is removed, since it would no longer match.

    Parameters
    ----------
    rows : sequence of dict
        The runs' rows.
    out : pathlib.Path
        The study's directory.

    Returns
    -------
    list of pathlib.Path
        The paths written.
    """
    import csv
    import io

    from slungload.analysis.io import atomic_write_bytes

    paths = []
    if parquet_available():
        import pyarrow as pa
        import pyarrow.parquet as pq

        cols = {c: [r.get(c) for r in rows] for c in COLUMNS}
        sink = pa.BufferOutputStream()
        pq.write_table(pa.table(cols), sink)
        paths.append(atomic_write_bytes(out / "runs.parquet", sink.getvalue().to_pybytes()))
    else:
        (out / "runs.parquet").unlink(missing_ok=True)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow(["" if r.get(c) is None else _csv_value(r.get(c)) for c in COLUMNS])
    paths.append(atomic_write_bytes(out / "runs.csv", buf.getvalue().encode("utf-8")))
    return paths


def _csv_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)
