"""Many pick-up-and-transport flights stepped together, in compiled code.

:class:`PickUpTransportVectorEnv` keeps the state of ``num_envs`` flights in arrays
stacked along a first axis (the arrays a :class:`~slungload.simulation.stepper.Flight`
holds: state, flags, input, the mission's arrays, the kernel's workspace, events, the
sensors' delay buffer) and steps them in one compiled call per thread
(:func:`slungload.envs.kernel.step_envs`, which releases the GIL): the actions come in
as one array, and the observations, rewards and flags come out of compiled code, the
very function (:func:`~slungload.envs.kernel.step_env`) that steps one
:class:`~slungload.envs.pickup.PickUpTransportEnv`. It behaves exactly as
``gymnasium.vector.SyncVectorEnv`` over ``num_envs`` such environments seeded alike
(next-step autoreset, ``reset(seed=s)`` seeding sub-environment ``i`` with ``s + i``,
``options["reset_mask"]``), bit for bit (tests/test_envs.py). Each sub-environment's
sensor noise is seeded per flight and control period, so the threads' interleaving does
not matter. Only the resets run in Python (a new flight, its arrays copied into the
stack: about half a millisecond each, once per episode).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Unpack

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from slungload._checks import is_int
from slungload.envs import kernel as ek
from slungload.envs.pickup import EnvOptions, PickUpTransportEnv
from slungload.models import layout as ly
from slungload.simulation import kernel as kn
from slungload.simulation.stepper import Flight

#: the entries of Flight.stat stacked per environment (those before the wind series,
#: which is the mission's and shared: only the sensor seed and the start differ between
#: episodes)
_STAT_STACKED = kn.A_W

#: with ``num_threads=None``, threads from this many sub-environments on (fewer: one)
THREADS_FROM_ENVS = 32

#: the names of the status and failure codes, indexed by code (for the infos)
_STATUS_NAMES = np.array([ly.STATUS_NAMES[k] for k in range(len(ly.STATUS_NAMES))], dtype=object)
_FAILURE_NAMES = np.array(ek.FAILURE_NAMES, dtype=object)


class PickUpTransportVectorEnv(VectorEnv):
    """``num_envs`` :class:`~slungload.envs.pickup.PickUpTransportEnv` stepped together in
    compiled code, in ``num_threads`` threads.

    Args:
        num_envs: number of sub-environments.
        num_threads: worker threads, each stepping a contiguous range of the
            sub-environments in one compiled call (``None``, the default: the number of
            cores from :data:`THREADS_FROM_ENVS` sub-environments on, else 1; 1 steps
            them all in the calling thread; never more than ``num_envs``).
        copy: return copies of the batched observations (as ``SyncVectorEnv``).
        **env_options: the keyword arguments of
            :class:`~slungload.envs.pickup.PickUpTransportEnv`
            (:class:`~slungload.envs.pickup.EnvOptions`: ``mission``, ``model``,
            ``action_mode``, ``frame_skip``, ``horizon_s``, ...), the same for every
            sub-environment; an unknown one is refused by that constructor.

    Spaces: ``observation_space`` ``Box(num_envs, 31)`` and ``action_space``
    ``Box(-1, 1, (num_envs, 4))`` (``batch_space`` of the single spaces). ``step``
    returns the batched observations (float32), rewards (float64), terminations and
    truncations, and the infos as ``SyncVectorEnv`` gathers them (a key ``k`` with a
    mask ``_k``; ``load_error_m`` only for the sub-environments in transport).
    Autoreset is gymnasium's default next-step mode: the ``step`` after a sub-episode
    ends resets that sub-environment (its action ignored; reward 0, flags False, the
    reset's observation and info).
    """

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 2,
        num_threads: int | None = None,
        copy: bool = True,
        **env_options: Unpack[EnvOptions],
    ) -> None:
        if not is_int(num_envs):
            raise TypeError(f"num_envs: must be an int (got {num_envs!r})")
        if num_envs < 1:
            raise ValueError(f"num_envs: must be >= 1 (got {num_envs})")
        if num_threads is not None and not is_int(num_threads):
            raise TypeError(f"num_threads: must be an int or None (got {num_threads!r})")
        if num_threads is not None and num_threads < 1:
            raise ValueError(f"num_threads: must be >= 1 (got {num_threads})")
        #: the sub-environments' settings, spaces and reset (one validated environment)
        self.template = PickUpTransportEnv(**env_options)
        self.num_envs = n = int(num_envs)
        self.render_mode = None
        self.copy = copy
        if num_threads is None:  # a hand-off costs more than a few environments' frames
            num_threads = (os.cpu_count() or 1) if n >= THREADS_FROM_ENVS else 1
        n_threads = num_threads
        self.num_threads = int(min(n_threads, n))
        self._pool = (
            ThreadPoolExecutor(self.num_threads, thread_name_prefix="slungload-env")
            if self.num_threads > 1
            else None
        )
        edges = np.linspace(0, n, self.num_threads + 1).round().astype(int)
        self._ranges = [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]
        env0 = self.template
        self.single_observation_space = env0.observation_space
        self.single_action_space = env0.action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self._E = env0._E.copy()
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._obs = np.zeros((n, ek.OBS_DIM), dtype=np.float32)
        self._info = np.zeros((n, ek.NI))
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._ready = np.zeros(n, dtype=np.bool_)
        self._log = np.empty((0, kn.NLOG))  # the environments keep no log
        self._X: np.ndarray | None = None  # the stack, allocated at the first reset

    # --- the stacked state ----------------------------------------------------------
    def _allocate(self, f: Flight) -> None:
        """Arrays for ``num_envs`` flights shaped as flight ``f``'s."""
        n = self.num_envs
        self._X = np.zeros((n, *f.x.shape))
        self._FLAGS = np.zeros((n, *f.flags.shape), dtype=f.flags.dtype)
        self._U = np.zeros((n, ly.NU))
        self._STAT = tuple(np.zeros((n, *np.shape(v))) for v in f.stat[:_STAT_STACKED]) + (
            f.stat[_STAT_STACKED].copy(),
        )
        self._WK = tuple(np.zeros((n, *w.shape)) for w in f.wk)
        self._EVENTS = np.zeros((n, *f.events.shape))
        self._BUF = np.zeros((n, *f._sensor_buf.shape))

    def _load(self, i: int, f: Flight) -> None:
        """Put flight ``f`` into slot ``i`` of the stack."""
        if self._X is None:
            self._allocate(f)
        if not np.array_equal(f.stat[_STAT_STACKED], self._STAT[_STAT_STACKED]):
            raise RuntimeError("PickUpTransportVectorEnv: a reset changed the wind series")
        self._X[i] = f.x
        self._FLAGS[i] = f.flags
        self._U[i] = f.u
        for k in range(_STAT_STACKED):
            self._STAT[k][i] = f.stat[k]
        for k, w in enumerate(f.wk):
            self._WK[k][i] = w
        self._EVENTS[i] = f.events
        self._BUF[i] = f._sensor_buf

    def _slot(self, i: int) -> tuple:
        """The arrays of slot ``i`` (views) in the order :func:`ek.observe_into` takes."""
        st = tuple(a[i] for a in self._STAT[:_STAT_STACKED]) + (self._STAT[_STAT_STACKED],)
        return self._X[i], self._FLAGS[i], st, tuple(w[i] for w in self._WK), self._BUF[i]

    def _reset_one(self, i: int, seed: int | None) -> None:
        if seed is not None or self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(seed)
        rng = self._rngs[i]
        assert rng is not None
        f = self.template.new_flight(rng)
        self._E[ek.E_TMAX] = f.t_max
        self._load(i, f)
        x, flags, st, wk, buf = self._slot(i)
        self._info[i] = 0.0
        ek.observe_into(
            x, flags, st, wk, buf, 0, self._E, self.template._obs_low,
            self.template._obs_high, self._obs[i], self._info[i],
        )  # fmt: skip

    # --- gymnasium API ----------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the sub-environments (``seed``: ``None``, an int ``s`` seeding
        sub-environment ``i`` with ``s + i``, or a list; ``options["reset_mask"]``: reset
        only those). Returns the batched observations and infos."""
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(f"seed: a list must have num_envs = {n} entries (got {len(seeds)})")
        mask = np.ones(n, dtype=np.bool_)
        if options is not None and "reset_mask" in options:
            mask = options["reset_mask"]
            if (
                not isinstance(mask, np.ndarray)
                or mask.shape != (n,)
                or mask.dtype != np.bool_
                or not mask.any()
            ):
                raise ValueError(
                    f"options['reset_mask']: must be a bool array of shape ({n},) "
                    "with at least one True"
                )
        if not self._ready[~mask].all():
            raise ValueError("options['reset_mask']: the first reset must reset every sub-env")
        for i in np.flatnonzero(mask):
            self._reset_one(int(i), seeds[i])
        self._ready[mask] = True
        self._autoreset[mask] = False
        return self._observations(), self._infos(mask)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every sub-environment with its action (next-step autoreset)."""
        if not self._ready.all():
            raise RuntimeError("PickUpTransportVectorEnv.step: call reset() first")
        shape = (self.num_envs, *self.single_action_space.shape)
        if np.shape(actions) != shape:  # before any sub-environment flies
            raise ValueError(f"actions: must have shape {shape} (got {np.shape(actions)})")
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError("actions: must be numbers in [-1, 1]") from None
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
            raise ValueError(f"actions: must be finite (not in sub-environments {bad.tolist()})")
        a = np.clip(a, -1.0, 1.0)
        skip = self._autoreset.copy()
        for i in np.flatnonzero(skip):
            self._reset_one(int(i), None)  # reward 0, flags False (its row is fresh)
        low, high = self.template._obs_low, self.template._obs_high
        args = (
            a, self._X, self._FLAGS, self._U, self._STAT, self._log, self._EVENTS, self._WK,
            self._BUF, self._E, low, high, skip, self._obs, self._info,
        )  # fmt: skip
        if self._pool is None:
            ek.step_envs(0, self.num_envs, *args)
        else:
            futures = [self._pool.submit(ek.step_envs, i0, i1, *args) for i0, i1 in self._ranges]
            for fut in futures:
                fut.result()
        info = self._info
        rewards = info[:, ek.I_REWARD].copy()
        terminated = info[:, ek.I_TERM] != 0.0
        truncated = info[:, ek.I_TRUNC] != 0.0
        self._autoreset = terminated | truncated
        return self._observations(), rewards, terminated, truncated, self._infos()

    def _observations(self) -> np.ndarray:
        return self._obs.copy() if self.copy else self._obs

    def _infos(self, mask: np.ndarray | None = None) -> dict[str, Any]:
        """The infos of the rows ``mask`` (all by default) as ``SyncVectorEnv`` gathers
        the single environments' (:func:`slungload.envs.pickup.info_dict`)."""
        n = self.num_envs
        m = np.ones(n, dtype=np.bool_) if mask is None else mask
        row = self._info
        status = np.full(n, None, dtype=object)
        failure = np.full(n, None, dtype=object)
        phase = np.full(n, None, dtype=object)
        status[m] = _STATUS_NAMES[row[m, ek.I_STATUS].astype(int)]
        failure[m] = _FAILURE_NAMES[row[m, ek.I_FAIL].astype(int)]
        transport = row[:, ek.I_PHASE] == 1.0
        phase[m] = np.where(transport[m], "transport", "pull")
        out: dict[str, Any] = {}

        def put(key: str, values: np.ndarray, present: np.ndarray) -> None:
            v = values.copy()
            if v.dtype != object:
                v[~present] = 0
            out[key], out["_" + key] = v, present.copy()

        put("status", status, m)
        put("failure", failure, m)
        put("t", row[:, ek.I_T], m)
        put("phase", phase, m)
        put("taut", row[:, ek.I_TAUT] != 0.0, m)
        put("load_on_ground", row[:, ek.I_GROUND] != 0.0, m)
        put("quad_error_m", row[:, ek.I_QERR], m)
        put("tracking_error_m", row[:, ek.I_TRACK], m)
        if (m & transport).any():
            put("load_error_m", row[:, ek.I_LERR], m & transport)
        return out

    @property
    def times(self) -> np.ndarray:
        """Each sub-environment's simulated time (s)."""
        if self._X is None:
            return np.zeros(self.num_envs)
        return self._WK[kn.W_RUN][:, kn.RUN_T].copy()

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the thread pool."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
