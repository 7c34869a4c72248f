"""Gymnasium environments for reinforcement learning (the ``gym`` extra).

Importing this package registers ``"slungload/PickUpTransport-v0"``:

- ``gymnasium.make("slungload/PickUpTransport-v0", **kwargs)``:
  :class:`~slungload.envs.pickup.PickUpTransportEnv` (keyword arguments as its
  constructor's: ``mission``, ``model``, ``action_mode``, ``frame_skip``, ...);
- ``gymnasium.make_vec("slungload/PickUpTransport-v0", num_envs=N, **kwargs)``:
  :class:`~slungload.envs.vector.PickUpTransportVectorEnv` (the vector entry point;
  sub-environments stepped one after the other, or in a thread pool with ``num_threads``).

The environment ends its episodes itself (truncation at the mission's end or at
``horizon_s``), so no ``max_episode_steps`` is registered. See ``docs/gym.md``.
"""

from __future__ import annotations

from slungload._checks import install_hint

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - exercised without gymnasium only
    raise ImportError(f"slungload.envs needs gymnasium: {install_hint('gym')}") from exc

from slungload.envs.pickup import PickUpTransportEnv
from slungload.envs.vector import PickUpTransportVectorEnv

ENV_ID = "slungload/PickUpTransport-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="slungload.envs.pickup:PickUpTransportEnv",
        vector_entry_point="slungload.envs.vector:PickUpTransportVectorEnv",
    )

__all__ = ["ENV_ID", "PickUpTransportEnv", "PickUpTransportVectorEnv"]
