"""Evaluations: episodes of policies and of the planner, and the thesis's
Table 1 made from them exactly as ``drystack evaluate`` makes it."""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from . import _drystack
from .errors import InvalidArgumentError

PLANNERS = ("lookahead", "lookahead-learned", "lookahead-robust")


@dataclass
class Evaluation:
    """What :func:`evaluate` (or :func:`drystack.ray.evaluate`) gives.

    ``reports``: one dict per policy, the fields of ``drystack evaluate
    --json`` (``iou`` and ``ad`` summaries of IoU_30 and AD_30 over episodes,
    with ``mean``, ``std``, ``sem``, quantiles; timings; ``truncated_episodes``).
    ``episodes``: per policy, each episode's ``iou`` and ``ad`` after every
    step and its timings. ``table``: Table 1 as the command line prints it.
    """

    reports: list[dict[str, Any]] = field(default_factory=list)
    episodes: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    table: str = ""

    def __str__(self) -> str:
        return self.table

    def report(self, policy: str) -> dict[str, Any]:
        """The report of ``policy``."""
        for r in self.reports:
            if r["policy"] == policy:
                return r
        raise KeyError(policy)


def policy_names(policies: str | Sequence[str]) -> list[str]:
    """The policies of a comma-separated string or a sequence, checked non-empty."""
    names = [p.strip() for p in policies.split(",")] if isinstance(policies, str) else list(policies)
    if not names or any(not isinstance(p, str) or not p for p in names):
        raise InvalidArgumentError(f"policies must name at least one policy, got {policies!r}")
    return names


def planner_for(policy: str, planner: dict[str, Any] | None) -> dict[str, Any] | None:
    """The planner options of one policy: ``planner`` for a planner's name
    (with its ``policy`` key set), None for a policy over maps."""
    if policy not in PLANNERS:
        return None
    return dict(planner or {}, policy=policy)


def assemble(
    names: list[str],
    parts: dict[str, list[str]],
    walls: dict[str, float],
    planner: dict[str, Any] | None,
) -> Evaluation:
    """The evaluation of ``names`` from their episodes' JSON parts (any
    split, any order) and wall times, s."""
    out = Evaluation()
    for name in names:
        report = _drystack.evaluation_report(name, parts[name], walls[name], planner_for(name, planner))
        out.reports.append(json.loads(report))
        episodes = [e for text in parts[name] for e in json.loads(text)]
        out.episodes[name] = sorted(episodes, key=lambda e: e["index"])
    out.table = _drystack.evaluation_table([json.dumps(r) for r in out.reports])
    return out


def evaluate(
    policies: str | Sequence[str] = "random,random-goal,cross-correlation",
    episodes: int = 100,
    seed: int = 1,
    *,
    rocks: Any = "test",
    physics: str = "exact",
    threads: int | None = None,
    planner: dict[str, Any] | None = None,
    placement_noise: tuple[float, ...] | None = None,
) -> Evaluation:
    """``drystack evaluate`` in this process: ``episodes`` episodes of each
    policy, episode e seeded ``seed + e``, on ``threads`` Rust threads (None:
    all cores), the GIL released. ``rocks``: "test" (held out), "train",
    "standard", a folder of URDF rocks or a list of :class:`drystack.Rock`.
    ``planner``: the options of :class:`drystack.Planner`, for the planner's
    names ("lookahead", "lookahead-learned", "lookahead-robust").
    ``placement_noise``: a robot's placement error, ``(position m, yaw
    rad[, tilt rad])`` σ, drawn for every step from the episode's own
    stream (``drystack evaluate --placement-noise``); None places exactly."""
    names = policy_names(policies)
    parts, walls = {}, {}
    for name in names:
        t0 = time.perf_counter()
        text = _drystack.evaluate_episodes(
            name,
            episodes=episodes,
            seed=seed,
            rocks=rocks,
            physics=physics,
            threads=threads,
            planner=planner if name in PLANNERS else None,
            placement_noise=placement_noise,
        )
        walls[name] = time.perf_counter() - t0
        parts[name] = [text]
    return assemble(names, parts, walls, planner)
