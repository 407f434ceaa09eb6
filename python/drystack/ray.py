"""Ray, for the work that outgrows one machine: evaluations and the
teacher's labels as Ray tasks (``pip install ./python[ray]``).

Every task runs episodes whole on one core, episode e seeded ``seed + e``
wherever it runs, so the results are those of ``drystack evaluate`` and
``drystack label`` bit for bit, on one machine (a local ``ray.init()``,
made here when none is running) or on a cluster: ``ray start --head`` on
one node, ``ray start --address HEAD:6379`` on the others (each with this
package installed), then ``address="auto"``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from typing import Any, Callable

from . import _drystack
from .errors import InvalidArgumentError
from .evaluation import PLANNERS, Evaluation, assemble, policy_names


def _ray(address: str | None, workers: int | None) -> Any:
    """The ray module, initialised (locally with ``workers`` CPUs when no
    address is given and none is running)."""
    try:
        import ray
    except ImportError as e:  # pragma: no cover - the extra is missing
        raise ImportError("drystack.ray needs Ray: pip install './python[ray]'") from e
    if not ray.is_initialized():
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    return ray


def _workers(ray: Any, workers: int | None) -> int:
    if workers is None:
        workers = int(ray.cluster_resources().get("CPU", 1))
    if not isinstance(workers, int) or workers < 1:
        raise InvalidArgumentError(f"workers must be an int of at least 1, got {workers!r}")
    return workers


def _bounded(
    ray: Any, jobs: Iterable[Callable[[], Any]], limit: int, done: Callable[[Any, Any], None]
) -> None:
    """Runs ``jobs`` (each starts one task and gives its ObjectRef) with at
    most ``limit`` in flight, calling ``done(key, result)`` as each ends."""
    pending: dict[Any, Any] = {}
    queue = iter(jobs)
    while True:
        while len(pending) < limit:
            job = next(queue, None)
            if job is None:
                break
            key, ref = job()
            pending[ref] = key
        if not pending:
            return
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            done(pending.pop(ref), ray.get(ref))


def _episodes(
    policy: str,
    first: int,
    count: int,
    seed: int,
    rocks: str,
    physics: str,
    planner: dict[str, Any] | None,
    placement_noise: tuple[float, ...] | None,
) -> str:
    return _drystack.evaluate_episodes(
        policy,
        episodes=count,
        first=first,
        seed=seed,
        rocks=rocks,
        physics=physics,
        threads=1,
        planner=planner,
        placement_noise=placement_noise,
    )


def _label(settings: str, episode: int) -> bytes:
    # One core per task, as Ray counts them.
    return _drystack.label_episode(settings, episode, threads=1)


def evaluate(
    policies: str | Sequence[str] = "random,random-goal,cross-correlation",
    episodes: int = 100,
    seed: int = 1,
    *,
    rocks: str = "test",
    physics: str = "exact",
    planner: dict[str, Any] | None = None,
    placement_noise: tuple[float, ...] | None = None,
    workers: int | None = None,
    chunk: int = 1,
    address: str | None = None,
    progress: bool = True,
) -> Evaluation:
    """:func:`drystack.evaluate` as Ray tasks: each task runs ``chunk``
    episodes of one policy on one core, at most ``workers`` at a time (None:
    every CPU of the cluster). The table is ``drystack evaluate``'s for the
    same seeds (the timing columns are per core, as there). ``rocks`` is a
    set's name or a folder every node can read; ``placement_noise`` as for
    :func:`drystack.evaluate`."""
    if not isinstance(episodes, int) or episodes < 1:
        raise InvalidArgumentError(f"episodes must be an int of at least 1, got {episodes!r}")
    if not isinstance(chunk, int) or chunk < 1:
        raise InvalidArgumentError(f"chunk must be an int of at least 1, got {chunk!r}")
    if not isinstance(rocks, str):
        raise InvalidArgumentError("drystack.ray.evaluate takes rocks by name or folder (str)")
    names = policy_names(policies)
    ray = _ray(address, workers)
    limit = _workers(ray, workers)
    task = ray.remote(num_cpus=1)(_episodes)
    parts: dict[str, list[str]] = {n: [] for n in names}
    started: dict[str, float] = {}
    walls: dict[str, float] = {}
    left = dict.fromkeys(names, episodes)

    def jobs() -> Iterator[Callable[[], Any]]:
        for name in names:
            options = planner if name in PLANNERS else None
            for first in range(0, episodes, chunk):
                count = min(chunk, episodes - first)

                def start(
                    name: str = name,
                    first: int = first,
                    count: int = count,
                    options: dict[str, Any] | None = options,
                ) -> tuple[tuple[str, int], Any]:
                    started.setdefault(name, time.perf_counter())
                    ref = task.remote(name, first, count, seed, rocks, physics, options, placement_noise)
                    return (name, count), ref

                yield start

    def done(key: tuple[str, int], text: str) -> None:
        name, count = key
        parts[name].append(text)
        left[name] -= count
        if left[name] == 0:
            walls[name] = time.perf_counter() - started[name]
        if progress:
            print(
                f"drystack.ray.evaluate: {name} {episodes - left[name]}/{episodes} episodes",
                file=sys.stderr,
                flush=True,
            )

    _bounded(ray, jobs(), limit, done)
    return assemble(names, parts, walls, planner)


def label(
    out: str,
    episodes: int,
    *,
    seed: int = 1_000_000,
    rocks: str = "train",
    episode_length: int = 30,
    physics: str = "exact",
    planner: dict[str, Any] | None = None,
    rollout: str = "teacher",
    teacher_share: float = 0.0,
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """``drystack label`` as Ray tasks: the teacher (the planner with
    ``planner``'s options) labels episodes ``0..episodes`` into the folder
    ``out`` (one shard per episode, written here as each task ends, and the
    manifest after it), which the Rust trainer reads (``drystack imitate``).
    A folder already partly labelled with the same settings resumes; one of
    other settings is refused. ``rollout``: "teacher" or "learned" (the
    shipped network takes the steps but for ``teacher_share`` of them).
    Returns ``shards``, ``states``, ``made``, ``made_states`` and ``wall_s``."""
    settings = _drystack.label_settings(
        seed=seed,
        rocks=rocks,
        episode_length=episode_length,
        physics=physics,
        planner=planner,
        rollout=rollout,
        teacher_share=teacher_share,
    )
    folder = _drystack.LabelFolder(out, settings, episodes)
    todo = folder.todo()
    have = episodes - len(todo)
    t0 = time.perf_counter()
    made = {"shards": 0, "states": 0}
    if todo:
        ray = _ray(address, workers)
        limit = _workers(ray, workers)
        task = ray.remote(num_cpus=1)(_label)

        def jobs() -> Iterator[Callable[[], Any]]:
            for e in todo:

                def start(e: int = e) -> tuple[int, Any]:
                    return e, task.remote(settings, e)

                yield start

        def done(e: int, shard: Any) -> None:
            header = folder.add(shard)
            made["shards"] += 1
            made["states"] += header["states"]
            if progress:
                print(
                    f"drystack.ray.label: episode {e} labelled ({header['states']} states, "
                    f"{have + made['shards']}/{episodes} shards)",
                    file=sys.stderr,
                    flush=True,
                )

        _bounded(ray, jobs(), limit, done)
    return {
        "shards": have + made["shards"],
        "states": folder.states,
        "made": made["shards"],
        "made_states": made["states"],
        "wall_s": time.perf_counter() - t0,
    }
