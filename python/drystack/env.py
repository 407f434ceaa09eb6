"""The Gymnasium environment over drystack's Rust environment."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
from gymnasium import spaces

from ._drystack import Env

if TYPE_CHECKING:
    import numpy.typing as npt

    from ._drystack import Info, Maps


class StackEnv(gymnasium.Env):
    """Place T rocks one by one to fill a goal volume (the thesis's task).

    Observation: a ``Dict`` of float32 maps in metres, ``overhead`` and
    ``goal`` (rows × cols, 128 × 128 at the thesis's site) and ``object``
    (the rock to place, seen from below; 32 × 32). Action: ``Discrete(97·97)``
    flat placements i · 97 + j, or with ``yaws=n`` a ``MultiDiscrete([n,
    97·97])`` of (yaw index, placement), yaw k turning the rock by 2πk/n.
    ``info`` carries IoU_t (``iou``), AD_t (``ad``) and DIoU_t (``diou``).
    Every keyword but ``render_mode`` and ``yaws`` is the Rust
    ``EnvConfig``'s: ``episode_length`` (30), ``goal_ratio`` (0.25),
    ``reward`` ("iou", "or", "diou", "dor"), ``reward_scale`` (1),
    ``physics`` ("exact": PyBullet bit for bit, or "fast"), ``rocks``
    ("test": the held-out standard rocks, "train", "standard", a folder of
    URDF rocks or a list of :class:`drystack.Rock`), ``reference_heights``
    (True), the placing procedure's ``place_time_limit`` (s, 300),
    ``velocity_threshold`` (m/s, 0.01), ``min_contacts`` (3) and
    ``smooth_placing`` (True), the ``site`` ("thesis", a scale factor, or a
    dict of ``pixel``, ``rows``, ``cols``, ``object_pixels``, ``max_z``, as
    :func:`drystack.site_for_stones` makes), and a scanned ground:
    ``ground`` (a ``(vertices, triangles)`` mesh, m, world frame) or
    ``ground_points`` (an (n, 3) cloud, made into a height field of
    ``ground_cell`` m cells, 0.01).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}  # noqa: RUF012 (Gymnasium's Env declares it a plain class attribute)

    def __init__(self, render_mode: str | None = None, yaws: int | None = None, **config: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            from .errors import InvalidArgumentError

            raise InvalidArgumentError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if yaws is not None and (not isinstance(yaws, int) or yaws < 1 or yaws > 360):
            from .errors import InvalidArgumentError

            raise InvalidArgumentError(f"yaws must be an int from 1 to 360, got {yaws!r}")
        self._env = Env(**config)
        #: The site (a dict of ``pixel``, ``rows``, ``cols``, ``object_pixels``,
        #: ``max_z``), for ``policy.act(obs, site=env.site)`` off the thesis's.
        self.site = self._env.site
        self.render_mode = render_mode
        self.yaws = yaws
        rows, cols = self._env.map_shape
        side = self._env.object_side
        top = np.float32(self._env.max_z)
        self.observation_space = spaces.Dict(
            {
                "overhead": spaces.Box(0.0, top, (rows, cols), np.float32),
                "goal": spaces.Box(0.0, top, (rows, cols), np.float32),
                "object": spaces.Box(0.0, top, (side, side), np.float32),
            }
        )
        n = self._env.action_count
        self.action_space = spaces.Discrete(n) if yaws is None else spaces.MultiDiscrete([yaws, n])

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Maps, Info]:
        super().reset(seed=seed)
        if seed is None:
            # Gymnasium's seeding: the first reset without a seed draws one.
            seed = int(self.np_random.integers(0, 2**63 - 1))
        return self._env.reset(seed)

    def step(self, action: Any) -> tuple[Maps, float, bool, bool, Info]:
        if self.yaws is None:
            flat, yaw = int(action), 0.0
        else:
            k, flat = (int(x) for x in np.asarray(action).reshape(2))
            if not 0 <= k < self.yaws:
                from .errors import OutOfRangeError

                raise OutOfRangeError(f"yaw index {k} is outside 0..{self.yaws}")
            yaw = 2.0 * np.pi * k / self.yaws
        return self._env.step(flat, yaw)

    def step_with_yaw(self, action: int, yaw: float) -> tuple[Maps, float, bool, bool, Info]:
        """Places at flat action ``action`` turned by ``yaw`` rad, any angle
        (a policy's ``act`` gives both); otherwise as :meth:`step`."""
        return self._env.step(int(action), float(yaw))

    def render(self) -> npt.NDArray[np.uint8] | None:
        if self.render_mode == "rgb_array":
            return self._env.render()
        return None
