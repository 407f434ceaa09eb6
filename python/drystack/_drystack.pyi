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

class Policy:
    """A policy by name ("learned", "cross-correlation", "random-goal", "random", ...)."""

    def __init__(self, name: str, seed: int = 0) -> None: ...
    def act(self, observation: Maps) -> Tuple[int, float]:
        """(flat action i · 97 + j, yaw in rad) for an observation of the thesis's site."""
    @property
    def name(self) -> str: ...

class VecEnv:
    """N environments stepped at once on Rust threads (the GIL released)."""

    def __init__(
        self,
        num_envs: int,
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
    def reset(self, seed: int) -> Tuple[Maps, list[Info]]:
        """Environment k reset with seed + k; the maps stacked along a first axis."""
    def reset_one(self, k: int, seed: Optional[int] = None) -> Tuple[Maps, Info]: ...
    def step(self, actions: list[int]) -> Tuple[Maps, list[float], list[bool], list[bool], list[Info]]:
        """One flat action per environment; -1 leaves that environment as it is."""
    @property
    def num_envs(self) -> int: ...

class Rock:
    """A rock: mesh (m, its own frame), mass properties and friction."""

    @staticmethod
    def standard(index: int) -> "Rock": ...
    @staticmethod
    def generate(irregularity: float, seed: int) -> "Rock": ...
    @staticmethod
    def from_mesh(
        vertices: npt.NDArray[np.float64],
        triangles: npt.NDArray[np.int64],
        density: float = 2700.0,
        friction: float = 0.6,
    ) -> "Rock": ...
    @staticmethod
    def from_file(path: str, units: str = "auto", density: float = 2700.0) -> "Rock": ...
    @property
    def mass(self) -> float: ...
    @property
    def com(self) -> npt.NDArray[np.float64]: ...
    @property
    def inertia(self) -> npt.NDArray[np.float64]: ...
    @property
    def friction(self) -> float: ...
    @property
    def vertices(self) -> npt.NDArray[np.float64]: ...
    @property
    def triangles(self) -> npt.NDArray[np.uint32]: ...
    @property
    def convex_pieces(self) -> int: ...
    def write_obj(self, path: str) -> None: ...
    def write_urdf(self, path: str, mesh_file: str) -> None: ...

class Scene:
    """A controller's own scene: rocks at their measured rests, a goal, and the planner."""

    def __init__(self, *, physics: str = "exact") -> None: ...
    def set_goal(self, x0: float, y0: float, x1: float, y1: float) -> None: ...
    def add_rock(
        self, rock: Rock, position: list[float], orientation: list[float] = [0.0, 0.0, 0.0, 1.0]
    ) -> None: ...
    def plan(self, rocks: list[Rock], *, candidates: int = 6, yaws: int = 8, seed: int = 0) -> dict[str, object]:
        """Where to place rocks[0]: pose, yaw, action, predicted rest and outcome."""
    def iou(self) -> Optional[float]: ...
    @property
    def rock_count(self) -> int: ...
