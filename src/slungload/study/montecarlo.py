"""Monte Carlo robustness studies: sample the uncertainties, fly, tabulate, summarise.

A study is the nominal mission (the controller's model, with its gains), a plant model,
a seed and a number of runs. Run ``i`` draws its uncertainties from
``numpy.random.default_rng([seed, i])``, so every run can be repeated on its own, in
any order, on any machine, and a study can be resumed or extended without redoing the
runs it has (:func:`run_study`). The distributions are the mission's ``[montecarlo]``
table (:class:`slungload.config.MonteCarlo`); what each uncertainty draws and changes
is one entry of :data:`slungload.study.uncertainties.UNCERTAINTIES`.

What the plant gets and the controller does not know: load mass, cable length, initial
load position, wind (steady, with a random horizontal direction, plus Dryden gusts)
with drag on load and airframe, motor time constants and a degraded rotor. What the
controller gets: sensor delay and noise.

The study lives in four modules, re-exported here: :mod:`slungload.study.runs` (rows,
sampling, one run), :mod:`slungload.study.backends` (threads, Dask),
:mod:`slungload.study.checkpoint` (the study directory, resume) and
:mod:`slungload.study.summary` (rates, percentiles, tables).
"""

from __future__ import annotations

from slungload.study.backends import (
    NO_WORKER_TIMEOUT_S,
    SCHEDULER_SCHEMES,
    NoWorkers,
    SchedulerUnreachable,
    connect,
    dask_backend,
    local_backend,
)
from slungload.study.checkpoint import (
    CHECKPOINT,
    STUDY_FILE,
    StudyMismatch,
    check_study_dir,
    read_checkpoint,
    run_study,
)
from slungload.study.runs import (
    COLUMNS,
    ERROR_LABELS,
    METRIC_KEYS,
    STUDY_FORMAT,
    Study,
    StudyInterrupted,
    replay,
    run_chunk,
    run_one,
    sampled_missions,
    succeeded,
    support_error,
)
from slungload.study.summary import (
    PERCENTILES,
    parquet_available,
    summarise,
    summary_markdown,
    wilson_interval,
    write_tables,
)
from slungload.study.uncertainties import (
    FEEDS,
    INPUT_KEYS,
    INPUT_UNITS,
    UNCERTAINTIES,
    run_missions,
    sample_inputs,
)

__all__ = [
    "CHECKPOINT",
    "COLUMNS",
    "ERROR_LABELS",
    "FEEDS",
    "INPUT_KEYS",
    "INPUT_UNITS",
    "METRIC_KEYS",
    "NO_WORKER_TIMEOUT_S",
    "NoWorkers",
    "PERCENTILES",
    "SCHEDULER_SCHEMES",
    "STUDY_FILE",
    "STUDY_FORMAT",
    "SchedulerUnreachable",
    "Study",
    "StudyInterrupted",
    "StudyMismatch",
    "UNCERTAINTIES",
    "check_study_dir",
    "connect",
    "dask_backend",
    "local_backend",
    "parquet_available",
    "read_checkpoint",
    "replay",
    "run_chunk",
    "run_missions",
    "run_one",
    "run_study",
    "sample_inputs",
    "sampled_missions",
    "succeeded",
    "summarise",
    "summary_markdown",
    "support_error",
    "wilson_interval",
    "write_tables",
]
