"""Type stubs of the Rust core (``drystack._drystack``)."""

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from typing_extensions import Self, TypeAlias, final

__all__ = [
    "Env",
    "Error",
    "LabelFolder",
    "Planner",
    "Policy",
    "Rock",
    "Scene",
    "VecEnv",
    "elevation_map",
    "evaluate_episodes",
    "evaluation_report",
    "evaluation_table",
    "label_episode",
    "label_settings",
    "rock_object_map",
    "rust_step_seconds",
    "site_for_stones",
    "turned_object_map",
    "version",
]

Maps: TypeAlias = dict[str, npt.NDArray[np.float32]]
Info: TypeAlias = dict[str, object]
Rocks: TypeAlias = str | os.PathLike[str] | Sequence[Rock] | None

class Error(Exception):
    """Base class of every error drystack raises, with the library's message."""

def version() -> str:
    """The library's version."""

@final
class Env:
    """The stacking environment (PyBullet-exact by default); ``step`` releases the GIL."""

    def __new__(
        cls,
        *,
        episode_length: int = 30,
        goal_ratio: float = 0.25,
        reward: str = "iou",
        reward_scale: float = 1.0,
        physics: str = "exact",
        rocks: Rocks = None,
        reference_heights: bool = True,
        place_time_limit: float | None = None,
        velocity_threshold: float = 0.01,
        min_contacts: int = 3,
        smooth_placing: bool = True,
        site: str | float | dict[str, float] | None = None,
        ground: tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]] | None = None,
        ground_points: npt.NDArray[np.float64] | None = None,
        ground_cell: float = 0.01,
        placement_noise: tuple[float, ...] | None = None,
    ) -> Self: ...
    def reset(self, seed: int | None = None) -> tuple[Maps, Info]:
        """Starts an episode: (observation, info)."""
    def step(self, action: int, yaw: float = 0.0) -> tuple[Maps, float, bool, bool, Info]:
        """Places the next rock at flat action ``action`` turned by ``yaw`` (rad)."""
    def observation(self) -> Maps:
        """The current maps (m)."""
    def render(self, scale: int = 4) -> npt.NDArray[np.uint8]:
        """The scene from above with the goal, (h, w, 3) RGB."""
    @property
    def site(self) -> dict[str, float]:
        """pixel (m), rows, cols, object_pixels, max_z (m)."""
    @property
    def action_count(self) -> int: ...
    @property
    def map_shape(self) -> tuple[int, int]: ...
    @property
    def object_side(self) -> int: ...
    @property
    def max_z(self) -> float: ...
    @property
    def episode_length(self) -> int: ...

@final
class Policy:
    """A policy by name ("learned", "cross-correlation", "random-goal", "random", ...)."""

    def __new__(cls, name: str, seed: int = 0) -> Self: ...
    @staticmethod
    def from_checkpoint(path: str) -> Policy:
        """The greedy policy of a Q-network saved as safetensors."""
    def act(self, observation: Maps, site: str | float | dict[str, float] | None = None) -> tuple[int, float]:
        """(flat action i · 97 + j, yaw in rad) for an observation of the thesis's site."""
    @property
    def name(self) -> str: ...

@final
class VecEnv:
    """N environments stepped at once on Rust threads (the GIL released)."""

    def __new__(
        cls,
        num_envs: int,
        *,
        episode_length: int = 30,
        goal_ratio: float = 0.25,
        reward: str = "iou",
        reward_scale: float = 1.0,
        physics: str = "exact",
        rocks: Rocks = None,
        reference_heights: bool = True,
        place_time_limit: float | None = None,
        velocity_threshold: float = 0.01,
        min_contacts: int = 3,
        smooth_placing: bool = True,
        site: str | float | dict[str, float] | None = None,
        ground: tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]] | None = None,
        ground_points: npt.NDArray[np.float64] | None = None,
        ground_cell: float = 0.01,
        placement_noise: tuple[float, ...] | None = None,
    ) -> Self: ...
    def reset(self, seed: int) -> tuple[Maps, list[Info]]:
        """Environment k reset with seed + k; the maps stacked along a first axis."""
    def reset_one(self, k: int, seed: int | None) -> tuple[Maps, Info]: ...
    def step(self, actions: list[int]) -> tuple[Maps, list[float], list[bool], list[bool], list[Info]]:
        """One flat action per environment; -1 leaves that environment as it is."""
    @property
    def num_envs(self) -> int: ...

@final
class Rock:
    """A rock: mesh (m, its own frame), mass properties and friction."""

    @staticmethod
    def standard(index: int) -> Rock: ...
    @staticmethod
    def generate(irregularity: float, seed: int) -> Rock: ...
    @staticmethod
    def from_mesh(
        vertices: npt.NDArray[np.float64],
        triangles: npt.NDArray[np.int64],
        density: float = 2700.0,
        friction: float = 0.6,
    ) -> Rock: ...
    @staticmethod
    def from_file(path: str, units: str = "auto", density: float = 2700.0) -> Rock: ...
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

@final
class Scene:
    """A controller's own scene: rocks at their measured rests, a goal, and the planner."""

    def __new__(cls, **options: Any) -> Self:
        """Options as Env's: physics, site, ground, ground_points, placing."""
    def set_goal(self, x0: float, y0: float, x1: float, y1: float) -> None: ...
    def add_rock(self, rock: Rock, position: list[float], orientation: list[float] = ...) -> None: ...
    def plan(
        self,
        rocks: list[Rock],
        *,
        seed: int = 0,
        faces: int | None = None,
        policy: str = "lookahead",
        **options: Any,
    ) -> dict[str, object]:
        """Where to place rocks[0]: pose, yaw, action, predicted rest and outcome."""
    def set_pose(self, index: int, position: list[float], orientation: list[float] = ...) -> None:
        """Corrects rock index's resting pose to the one measured."""
    def iou(self) -> float | None: ...
    @property
    def rock_count(self) -> int: ...

@final
class Planner:
    """The look-ahead planner; options are the Rust LookaheadConfig's fields."""

    def __new__(cls, policy: str = "lookahead", *, seed: int = 0, **options: Any) -> Self: ...
    def plan(self, env: Env) -> dict[str, object]:
        """Where to place env's next rock; env is left as it is."""
    def step(self, env: Env) -> tuple[Maps, float, bool, bool, Info, dict[str, object]]:
        """Plans and takes the step; the plan comes last."""
    @property
    def options(self) -> dict[str, object]: ...
    @property
    def policy(self) -> str: ...

def evaluate_episodes(
    policy: str,
    *,
    episodes: int,
    first: int = 0,
    seed: int = 1,
    rocks: Rocks = None,
    physics: str = "exact",
    threads: int | None = None,
    planner: dict[str, object] | None = None,
    placement_noise: tuple[float, ...] | None = None,
) -> str:
    """Episodes first..first+episodes (seeded seed + e) as JSON summaries."""

def evaluation_report(
    policy: str, episodes: list[str], wall_s: float, planner: dict[str, object] | None = None
) -> str:
    """The report (JSON) of episodes from evaluate_episodes."""

def evaluation_table(reports: list[str]) -> str:
    """Table 1 of reports, as drystack evaluate prints it."""

def rust_step_seconds(actions: list[int], seed: int, physics: str = "exact") -> float:
    """Wall time of the Rust StackEnv::step alone over actions (for the benchmark)."""

def label_settings(
    *,
    seed: int = 1_000_000,
    rocks: str = "train",
    episode_length: int = 30,
    physics: str = "exact",
    planner: dict[str, object] | None = None,
    rollout: str = "teacher",
    teacher_share: float = 0.0,
) -> str:
    """A labelling run's settings (JSON), as drystack label makes them."""

def label_episode(settings: str, episode: int, threads: int | None = None) -> bytes:
    """One episode labelled by the teacher: the shard's bytes."""

@final
class LabelFolder:
    """A labelling run's folder, which shards join one by one."""

    def __new__(cls, path: str, settings: str, episodes: int) -> Self: ...
    def todo(self) -> list[int]: ...
    def add(self, shard: bytes) -> dict[str, int]: ...
    @property
    def states(self) -> int: ...

def site_for_stones(width: float, depth: float, stone: float, object_pixels: int = 32) -> dict[str, float]:
    """The site (for site=) whose maps see stones up to stone m across."""

def rock_object_map(
    rock: Rock, *, yaw: float = 0.0, pixel: float = ..., side: int = 32
) -> npt.NDArray[np.float32]:
    """The object map of a rock's mesh turned by yaw (drystack.object_map)."""

def elevation_map(
    points: npt.NDArray[np.float64],
    *,
    origin: tuple[float, float] | None = None,
    pixel: float = ...,
    rows: int = 128,
    cols: int = 128,
    fill: str = "ground",
) -> npt.NDArray[np.float32]:
    """The overhead elevation map of a point cloud (m)."""

def turned_object_map(
    map: npt.NDArray[np.float32], yaw: float, centre: tuple[float, float] = ...
) -> npt.NDArray[np.float32]:
    """An object map turned by yaw from the map alone."""
