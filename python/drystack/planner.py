"""The physics-checked planner on an environment."""

from __future__ import annotations

from typing import Any

from . import _drystack
from .errors import InvalidArgumentError


def core_env(env: Any) -> _drystack.Env:
    """The Rust environment under ``env``: a :class:`drystack.StackEnv`
    (wrapped or not, as ``gymnasium.make`` returns it) or a ``drystack.Env``."""
    if isinstance(env, _drystack.Env):
        return env
    inner = getattr(env, "unwrapped", env)
    core = getattr(inner, "_env", None)
    if isinstance(core, _drystack.Env):
        return core
    raise InvalidArgumentError(
        f"the planner needs a drystack.StackEnv or drystack.Env, got {type(env).__name__}"
    )


class Planner:
    """The look-ahead planner (``drystack evaluate --policy lookahead``).

    Each decision simulates ``candidates`` proposals at each of ``yaws``
    yaws on copies of the environment and takes the best simulated outcome
    (IoU_t + 0.5·AD_t by default). ``policy`` is "lookahead",
    "lookahead-learned" (the shipped network and cross-correlation proposing,
    the shipped value network valuing) or "lookahead-robust" (each proposal
    scored over sampled placement errors of the environment's
    ``placement_noise``, or of its own ``noise``). The options are the
    Rust ``LookaheadConfig``'s fields: ``candidates`` (6), ``yaws`` (8),
    ``depth`` (0), ``visible_rocks`` (1), ``choose_rock`` (False),
    ``iou_weight`` (1), ``diou_weight`` (0), ``ad_weight`` (0.5),
    ``value_weight`` (0), ``physics`` (None: the environment's own, or
    "exact"/"fast"), ``jitter`` (0), ``proposer``, and robust planning's
    ``noise_samples`` (K, 0), ``noise`` (None: the environment's model, or
    ``(position m, yaw rad[, tilt rad])``), ``risk`` (λ, 0),
    ``screen_samples`` (0) and ``screen_keep`` (0). ``seed`` draws the
    stand-in rocks of a look-ahead; ``drystack evaluate`` seeds episode e's
    planner with the episode's seed.
    """

    def __init__(self, policy: str = "lookahead", *, seed: int = 0, **options: Any):
        self._planner = _drystack.Planner(policy, seed=seed, **options)

    def plan(self, env: Any) -> dict[str, Any]:
        """Where to place ``env``'s next rock (``env`` itself is left as it
        is): ``action`` (flat), ``yaw`` (rad), ``rock`` (its place in the
        queue), ``score``, ``proposals``, ``spread`` (a robust plan's
        ``(mean, std, samples)`` of its sampled scores, else None), ``predicted_iou``,
        ``predicted_ad``, ``predicted_rest`` and every simulated
        ``candidates`` entry. The GIL is released while it simulates."""
        return self._planner.plan(core_env(env))

    def step(self, env: Any) -> tuple[Any, float, bool, bool, dict[str, Any], dict[str, Any]]:
        """Plans and takes the step on ``env``: Gymnasium's ``(observation,
        reward, terminated, truncated, info)`` with the plan added last."""
        return self._planner.step(core_env(env))

    @property
    def options(self) -> dict[str, Any]:
        """Every setting of the planner, by name."""
        return self._planner.options

    @property
    def policy(self) -> str:
        return self._planner.policy
