"""A Gymnasium vector environment over drystack's ``VecStackEnv``."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ._drystack import Env, VecEnv
from .errors import InvalidArgumentError

INFO_KEYS = ("t", "iou", "ad", "diou", "rocks_outside", "rocks_in_goal")


class VecStackEnv(VectorEnv):
    """``num_envs`` stacking environments stepped at once on Rust threads,
    the GIL released while they simulate. Observations are the single
    environment's maps stacked along a first axis; actions one flat
    placement per environment. Environment k of ``reset(seed=s)`` is the
    single environment's episode of seed s + k. Autoreset is Gymnasium's
    default, ``NEXT_STEP``: the step after an environment's episode ends
    resets it (its action is ignored) and returns the new episode's first
    observation. The keywords are :class:`drystack.StackEnv`'s.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012 (Gymnasium's VectorEnv declares it a plain class attribute)

    def __init__(self, num_envs: int, **config: Any):
        self._envs = VecEnv(num_envs, **config)
        probe = Env(**config)
        rows, cols = probe.map_shape
        side, top = probe.object_side, np.float32(probe.max_z)
        self.num_envs = num_envs
        self.single_observation_space = spaces.Dict(
            {
                "overhead": spaces.Box(0.0, top, (rows, cols), np.float32),
                "goal": spaces.Box(0.0, top, (rows, cols), np.float32),
                "object": spaces.Box(0.0, top, (side, side), np.float32),
            }
        )
        self.single_action_space = spaces.Discrete(probe.action_count)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._ended = np.zeros(num_envs, dtype=bool)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, npt.NDArray[np.float32]], dict[str, Any]]:
        if seed is not None and (not isinstance(seed, (int, np.integer)) or seed < 0):
            raise InvalidArgumentError(
                f"seed must be an int >= 0 (environment k gets seed + k), got {seed!r}"
            )
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(0, 2**62))
        obs, infos = self._envs.reset(int(seed))
        self._ended[:] = False
        return obs, _vector_info(infos)

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[
        dict[str, npt.NDArray[np.float32]],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]:
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,) or not np.issubdtype(actions.dtype, np.integer):
            raise InvalidArgumentError(
                f"actions must be {self.num_envs} integers, got an array of shape {actions.shape} "
                f"and dtype {actions.dtype}"
            )
        chosen = [-1 if self._ended[k] else int(a) for k, a in enumerate(actions)]
        obs, rewards, terminated, truncated, infos = self._envs.step(chosen)
        for k in np.flatnonzero(self._ended):
            first, info = self._envs.reset_one(int(k), None)
            for key, value in first.items():
                obs[key][k] = value
            infos[k] = info
        ended = np.array(terminated, dtype=bool)
        cut = np.array(truncated, dtype=bool)
        self._ended = ended | cut
        return obs, np.array(rewards, dtype=np.float64), ended, cut, _vector_info(infos)


def _vector_info(infos: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-environment info dicts as Gymnasium's vector info: an array per
    key and its ``_key`` mask."""
    out: dict[str, Any] = {}
    for key in INFO_KEYS:
        have = np.array([key in i for i in infos], dtype=bool)
        out[key] = np.array([i.get(key, 0) for i in infos])
        out["_" + key] = have
    return out
