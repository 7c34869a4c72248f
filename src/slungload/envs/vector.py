"""Many pick-up-and-transport flights stepped together.

:class:`PickUpTransportVectorEnv` holds ``num_envs`` :class:`PickUpTransportEnv` and
steps them one after the other, or in a :class:`~concurrent.futures.ThreadPoolExecutor`
(``num_threads``); it behaves exactly as
``gymnasium.vector.SyncVectorEnv`` over the same sub-environments (next-step autoreset,
``reset(seed=s)`` seeds sub-environment ``i`` with ``s + i``, ``options["reset_mask"]``),
so its observations, rewards and flags equal those of ``num_envs`` single environments
seeded alike. Each sub-environment draws its sensor noise from its own seed
(:func:`slungload.simulation.stepper._seeded_measure` seeds numba's generator per flight
and control period), so the threads' interleaving does not matter.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from copy import deepcopy
from typing import Any, Unpack

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array, iterate

from slungload._checks import is_int
from slungload.envs.pickup import EnvOptions, PickUpTransportEnv


class PickUpTransportVectorEnv(VectorEnv):
    """``num_envs`` :class:`PickUpTransportEnv` stepped together (optionally in a thread
    pool).

    Args:
        num_envs: number of sub-environments.
        num_threads: worker threads (``None``: ``min(num_envs, os.cpu_count())``); 1, the
            default, steps them one after the other in the calling thread. Threads
            contend for the GIL over the Python of every step (observation, reward,
            info), which outweighs the compiled flight they run in parallel: on this
            project's 2-core machine 2 threads halved the throughput even at
            ``frame_skip = 50`` (docs/gym.md).
        copy: return copies of the batched observations (as ``SyncVectorEnv``).
        **env_options: the keyword arguments of :class:`PickUpTransportEnv`
            (:class:`~slungload.envs.pickup.EnvOptions`: ``mission``, ``model``,
            ``action_mode``, ``frame_skip``, ``horizon_s``, ...), the same for every
            sub-environment; an unknown one is refused by that constructor.

    Spaces: ``observation_space`` ``Box(num_envs, 31)`` and ``action_space``
    ``Box(-1, 1, (num_envs, 4))`` (``batch_space`` of the single spaces). ``step``
    returns the batched observations, rewards (float64), terminations and truncations
    and the infos as ``SyncVectorEnv`` gathers them (a key ``k`` with a mask ``_k``).
    Autoreset is gymnasium's default next-step mode: the ``step`` after a sub-episode
    ends resets that sub-environment (its action ignored; reward 0, flags False, the
    reset's observation and info).
    """

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 2,
        num_threads: int | None = 1,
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
        self.envs = [PickUpTransportEnv(**env_options) for _ in range(int(num_envs))]
        self.num_envs = int(num_envs)
        self.render_mode = self.envs[0].render_mode
        self.copy = copy
        n_threads = min(self.num_envs, os.cpu_count() or 1) if num_threads is None else num_threads
        self.num_threads = int(n_threads)
        self._pool = (
            ThreadPoolExecutor(self.num_threads, thread_name_prefix="slungload-env")
            if self.num_threads > 1
            else None
        )
        env0 = self.envs[0]
        self.single_observation_space = env0.observation_space
        self.single_action_space = env0.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._observations = create_empty_array(
            self.single_observation_space, n=self.num_envs, fn=np.zeros
        )
        self._env_obs: list[Any] = [None] * self.num_envs
        self._rewards = np.zeros(self.num_envs, dtype=np.float64)
        self._terminations = np.zeros(self.num_envs, dtype=np.bool_)
        self._truncations = np.zeros(self.num_envs, dtype=np.bool_)
        self._autoreset_envs = np.zeros(self.num_envs, dtype=np.bool_)

    def _map(self, fn: Any, items: Sequence[Any]) -> list[Any]:
        if self._pool is None:
            return [fn(*it) for it in items]
        return list(self._pool.map(lambda it: fn(*it), items))

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the sub-environments (``seed``: ``None``, an int ``s`` seeding
        sub-environment ``i`` with ``s + i``, or a list; ``options["reset_mask"]``: reset
        only those). Returns the batched observations and infos."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(
                f"seed: a list must have num_envs = {self.num_envs} entries (got {len(seeds)})"
            )
        options = None if options is None else dict(options)
        mask = np.ones(self.num_envs, dtype=np.bool_)
        if options is not None and "reset_mask" in options:
            mask = options.pop("reset_mask")
            if (
                not isinstance(mask, np.ndarray)
                or mask.shape != (self.num_envs,)
                or mask.dtype != np.bool_
                or not mask.any()
            ):
                raise ValueError(
                    f"options['reset_mask']: must be a bool array of shape ({self.num_envs},) "
                    "with at least one True"
                )
        idx = [i for i in range(self.num_envs) if mask[i]]
        results = self._map(
            lambda i: self.envs[i].reset(seed=seeds[i], options=options), [(i,) for i in idx]
        )
        infos: dict[str, Any] = {}
        for i, (obs, info) in zip(idx, results, strict=True):
            self._env_obs[i] = obs
            infos = self._add_info(infos, info, i)
        self._terminations[mask] = False
        self._truncations[mask] = False
        self._autoreset_envs[mask] = False
        self._observations = concatenate(
            self.single_observation_space, self._env_obs, self._observations
        )
        return (deepcopy(self._observations) if self.copy else self._observations), infos

    def _step_one(self, i: int, action: np.ndarray) -> tuple[Any, ...]:
        env = self.envs[i]
        if self._autoreset_envs[i]:
            obs, info = env.reset()
            return obs, 0.0, False, False, info
        return env.step(action)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every sub-environment with its action (next-step autoreset)."""
        shape = (self.num_envs, *self.single_action_space.shape)
        if np.shape(actions) != shape:  # before any sub-environment flies
            raise ValueError(f"actions: must have shape {shape} (got {np.shape(actions)})")
        acts = list(iterate(self.action_space, actions))
        results = self._map(self._step_one, list(enumerate(acts)))
        infos: dict[str, Any] = {}
        for i, (obs, rew, term, trunc, info) in enumerate(results):
            self._env_obs[i] = obs
            self._rewards[i] = rew
            self._terminations[i] = term
            self._truncations[i] = trunc
            infos = self._add_info(infos, info, i)
        self._observations = concatenate(
            self.single_observation_space, self._env_obs, self._observations
        )
        self._autoreset_envs = np.logical_or(self._terminations, self._truncations)
        return (
            deepcopy(self._observations) if self.copy else self._observations,
            np.copy(self._rewards),
            np.copy(self._terminations),
            np.copy(self._truncations),
            infos,
        )

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the thread pool and close the sub-environments."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        for env in self.envs:
            env.close()
