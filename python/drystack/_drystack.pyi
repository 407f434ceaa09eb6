"""Type stubs of the Rust core (``drystack._drystack``)."""

from typing import Optional, Tuple

import numpy as np
import numpy.typing as npt

Maps = dict[str, npt.NDArray[np.float32]]
Info = dict[str, object]

def version() -> str:
    """The library's version."""

class Env:
    """The stacking environment (PyBullet-exact by default); ``step`` releases the GIL."""

    def __init__(
        self,
        *,
        episode_length: int = 30,
        goal_ratio: float = 0.25,
        reward: str = "iou",
        reward_scale: float = 1.0,
        physics: str = "exact",
        rocks: str = "test",
        reference_heights: bool = True,
        place_time_limit: Optional[float] = None,
    ) -> None: ...
    def reset(self, seed: Optional[int] = None) -> Tuple[Maps, Info]:
        """Starts an episode: (observation, info)."""
    def step(self, action: int, yaw: float = 0.0) -> Tuple[Maps, float, bool, bool, Info]:
        """Places the next rock at flat action ``action`` turned by ``yaw`` (rad)."""
    def observation(self) -> Maps:
        """The current maps (m)."""
    def render(self, scale: int = 4) -> npt.NDArray[np.uint8]:
        """The scene from above with the goal, (h, w, 3) RGB."""
    @property
    def action_count(self) -> int: ...
    @property
    def map_shape(self) -> Tuple[int, int]: ...
    @property
    def object_side(self) -> int: ...
    @property
    def max_z(self) -> float: ...
    @property
    def episode_length(self) -> int: ...
