"""Run the episodes of (scenario, policy, seed) on several local processes, streaming to disk.

Determinism: every episode is a pure function of (scenario, env config, policy, episode seed).
The episode seed is derived from the evaluation seed, the scenario group's name, the scenario's
index in the group and the episode index (``episode_seed``), NOT from the policy (every policy
meets the same seeds) and not from the worker that runs it, so the results (everything but the
wall-clock timings) are identical whatever ``workers`` is. Each worker process builds its own
policies from their specs and caches them and the envs between episodes; torch runs
single-threaded in the evaluation (also with one worker), so that SB3 outputs do not depend on
the thread count.

Durability: the main process appends each finished episode as one JSON line to
``episodes.jsonl`` and flushes it at once, so an evaluation cut off part way (an error, Ctrl-C,
a killed job) leaves every finished episode on disk; ``load_episodes`` reads such a file (a
truncated last line is skipped) and ``resume=True`` runs only the missing episodes. Each line
carries the episode's fingerprint (``agents.evaluation.fingerprint``): a resumed run refuses
records made with other settings.

Scale: the tasks are made one at a time (``iter_tasks``) and handed to the local pool in
batches, and a procedural set makes its maps when first driven, so a run of 10^9 episodes or
10^5 maps starts at once. The local backend runs at most one worker per CPU
(``local_workers``).
"""

from __future__ import annotations

import itertools
import multiprocessing
import os
import signal
import sys
import zlib
from collections import OrderedDict
from collections.abc import Callable, Generator, Iterable, Iterator, Mapping, Sequence
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from agents.evaluation.episode import run_episode, run_episode_video
from agents.evaluation.fingerprint import (
    episode_fingerprint,
    load_records,
    record_line,
    resumed_episodes,
)
from agents.evaluation.metrics import EpisodeMetrics
from agents.evaluation.scenarios import ScenarioGroup
from agents.policies.protocol import Policy, policy_env_overrides
from agents.policies.registry import make_policy
from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env._util.fields import flag, integer, mapping, validate_fields
from dsbp_env._util.progress import progress_bar
from dsbp_env.envs.parallel import parallel_env
from dsbp_env.errors import short

EPISODES_FILE = "episodes.jsonl"
VIDEOS_DIR = "videos"
_ENV_CACHE_SIZE = 8
_BATCH_PER_WORKER = 16  # tasks handed to the pool at a time, per worker


class EvaluationError(RuntimeError):
    """An episode failed; the finished episodes are on disk (``path``)."""

    def __init__(self, message: str, path: Path | None = None, finished: int = 0) -> None:
        super().__init__(message)
        self.path = path
        self.finished = finished


@dataclass(frozen=True)
class PolicyEntry:
    """One evaluated policy: a ``make_policy`` spec, or a picklable zero-argument factory.

    ``label`` is the column name in the tables (default: the built policy's ``name``).
    """

    spec: str | None = None
    factory: Callable[[], Policy] | None = None
    label: str = ""

    def __post_init__(self) -> None:
        if (self.spec is None) == (self.factory is None):
            raise ValueError("PolicyEntry needs exactly one of spec (e.g. 'ppo=PATH') or factory")

    def build(self) -> Policy:
        """A fresh policy (``make_policy(spec)`` or ``factory()``)."""
        if self.factory is not None:
            return self.factory()

        assert self.spec is not None
        try:
            return make_policy(self.spec)
        except ImportError as exc:
            raise ValueError(
                f"policy {self.spec!r} is not available: {exc} (is its package "
                "installed? SB3 models need the rl extra: pip install 'dsbp[rl]')"
            ) from exc


@dataclass(frozen=True)
class EvaluationConfig:
    """How many episodes, which seed, how many processes; ``env`` holds extra EnvConfig keys."""

    episodes: int = integer(10, lo=1)  # episodes per (scenario group, policy); episode e on
    # scenario e % n
    seed: int = integer(0, lo=0)  # evaluation seed (episode seeds derive from it)
    workers: int = integer(1, lo=1)  # local processes (1: run in this process)
    video: bool = flag(False)  # MP4 of the first episode per (scenario group, policy)
    progress: bool = flag(True)  # tqdm progress bar on stderr
    env: dict[str, Any] = mapping(dict, "a dict of EnvConfig keys")  # EnvConfig keys for every
    # env

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class Task:
    """One episode to run."""

    group: int  # index of the scenario group
    scenario: int  # index of the scenario in the group
    policy: int  # index of the policy entry
    episode: int
    seed: int
    video: str | None = None  # video path (the first episode per group and policy)


class Backend(Protocol):
    """Where the episodes run: ``execute`` yields ``(task, metrics, error)`` as they finish."""

    def execute(
        self,
        tasks: Iterable[Task],
        n_tasks: int,
        groups: tuple[ScenarioGroup, ...],
        entries: tuple[PolicyEntry, ...],
        labels: tuple[str, ...],
        config: EvaluationConfig,
    ) -> Generator[tuple[Task, EpisodeMetrics | None, str | None], None, None]:
        """Run the ``n_tasks`` tasks of the (lazy) iterable ``tasks``; an episode's exception
        comes back as its error text.

        The runner closes the generator on an error or Ctrl-C: stop the work there.
        """
        ...


@dataclass
class EvaluationResult:
    """The finished episodes (sorted by group, scenario, policy, episode) and the files."""

    groups: tuple[ScenarioGroup, ...]
    labels: tuple[str, ...]
    config: EvaluationConfig
    episodes: list[EpisodeMetrics]
    out_dir: Path
    episodes_path: Path
    videos: dict[tuple[str, str], Path] = field(default_factory=dict)  # (group, policy) -> mp4


def episode_seed(seed: int, group: str, scenario_index: int, episode: int) -> int:
    """The env/policy seed of one episode: a 32-bit hash of (seed, group, scenario, episode)."""
    ss = np.random.SeedSequence(
        entropy=int(seed),
        spawn_key=(zlib.crc32(group.encode("utf-8")), int(scenario_index), int(episode)),
    )
    return int(ss.generate_state(1, np.uint32)[0])


def safe_name(text: str) -> str:
    """``text`` reduced to characters that are safe in file names."""
    out = "".join(c if c.isalnum() or c in "-_." else "_" for c in text)
    return out.strip("._") or "x"


def video_path(out_dir: Path, group: str, label: str) -> Path:
    """Where the video of (group, policy) goes."""
    return out_dir / VIDEOS_DIR / f"{safe_name(group)}__{safe_name(label)}.mp4"


# ---------------------------------------------------------------------------- validation
def prepare_policies(
    entries: Sequence[PolicyEntry],
    groups: Sequence[ScenarioGroup],
    env_config: dict[str, Any] | None = None,
) -> tuple[str, ...]:
    """Build every policy once and check it against every scenario group; returns the labels.

    Raises a ValueError naming the policy (unknown name, missing model file, a model whose
    observation or action space does not match the scenario's env, a label given twice).
    """

    if not entries:
        raise ValueError("give at least one policy (e.g. 'naive' and 'dsbp')")
    labels: list[str] = []
    for entry in entries:
        policy = entry.build()
        label = entry.label or str(getattr(policy, "name", "")) or (entry.spec or "policy")
        if label in labels:
            raise ValueError(f"policy {short(label)} is given twice; give each policy once")
        labels.append(label)
        check = getattr(policy, "check_env", None)
        for group in groups:
            env = parallel_env(group.scenarios[0], **_env_kwargs(env_config, policy))
            try:
                if callable(check):
                    try:
                        check(env)
                    except ValueError as exc:
                        raise ValueError(
                            f"policy {short(label)} does not fit scenario "
                            f"{short(group.name)}: {exc}"
                        ) from None
            finally:
                env.close()
    return tuple(labels)


def _env_kwargs(env_config: dict[str, Any] | None, policy: Policy) -> dict[str, Any]:
    """The policy's settings, then the evaluation's (which win: ``check_env`` then refuses a
    model whose recorded settings they contradict)."""
    return {**policy_env_overrides(policy), **(env_config or {})}


def iter_tasks(
    groups: Sequence[ScenarioGroup], labels: Sequence[str], config: EvaluationConfig, out_dir: Path
) -> Iterator[Task]:
    """Every episode of the evaluation, one at a time, in (group, policy, episode) order.

    Episode ``e`` of a group of ``n`` scenarios drives scenario ``e % n`` (a procedural set of
    N scenarios with ``episodes = N`` drives each once).
    """
    for g, group in enumerate(groups):
        n = len(group.scenarios)
        for p, label in enumerate(labels):
            for e in range(config.episodes):
                video = (
                    str(video_path(out_dir, group.name, label)) if config.video and e == 0 else None
                )
                yield Task(g, e % n, p, e, episode_seed(config.seed, group.name, e % n, e), video)


def make_tasks(
    groups: Sequence[ScenarioGroup], labels: Sequence[str], config: EvaluationConfig, out_dir: Path
) -> list[Task]:
    """Every episode of the evaluation as a list (``iter_tasks`` without the memory)."""
    return list(iter_tasks(groups, labels, config, out_dir))


def available_cpus() -> int:
    """CPUs this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def local_workers(requested: int, n_tasks: int) -> int:
    """Worker processes of the local backend: ``requested``, at most one per CPU and task."""
    return max(1, min(requested, available_cpus(), n_tasks))


# ---------------------------------------------------------------------------- workers
class _Worker:
    """Per-process state: the groups, the policy entries, and caches of policies and envs."""

    def __init__(
        self,
        groups: Sequence[ScenarioGroup],
        entries: Sequence[PolicyEntry],
        labels: Sequence[str],
        env_config: dict[str, Any],
    ) -> None:
        self.groups = tuple(groups)
        self.entries = tuple(entries)
        self.labels = tuple(labels)
        self.env_config = dict(env_config)
        self.policies: dict[int, Policy] = {}
        self.envs: OrderedDict[tuple[int, int, int, bool], Any] = OrderedDict()

    def policy(self, p: int) -> Policy:
        if p not in self.policies:
            policy = self.entries[p].build()
            torch = sys.modules.get("torch")  # None when its import is blocked
            if torch is not None:  # same numerics with any number of workers
                torch.set_num_threads(1)
            self.policies[p] = policy
        return self.policies[p]

    def env(self, task: Task, policy: Policy) -> Any:

        render = task.video is not None
        key = (task.group, task.scenario, task.policy, render)
        env = self.envs.get(key)
        if env is None:
            scenario = self.groups[task.group].scenarios[task.scenario]
            env = parallel_env(
                scenario,
                render_mode="rgb_array" if render else None,
                **_env_kwargs(self.env_config, policy),
            )
            self.envs[key] = env
            while len(self.envs) > _ENV_CACHE_SIZE:
                _, old = self.envs.popitem(last=False)
                old.close()
        else:
            self.envs.move_to_end(key)
        return env

    def run(self, task: Task) -> EpisodeMetrics:

        policy = self.policy(task.policy)
        env = self.env(task, policy)
        kwargs = {
            "group": self.groups[task.group].name,
            "scenario_index": task.scenario,
            "episode": task.episode,
            "label": self.labels[task.policy],
        }
        if task.video is not None:
            Path(task.video).parent.mkdir(parents=True, exist_ok=True)
            return run_episode_video(env, policy, task.seed, task.video, **kwargs)
        return run_episode(env, policy, task.seed, **kwargs)

    def close(self) -> None:
        for env in self.envs.values():
            env.close()
        self.envs.clear()


_STATE: _Worker | None = None


def _init_worker(
    groups: Sequence[ScenarioGroup],
    entries: Sequence[PolicyEntry],
    labels: Sequence[str],
    env_config: dict[str, Any],
) -> None:
    global _STATE
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the main process handles Ctrl-C
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    _STATE = _Worker(groups, entries, labels, env_config)


def _run_task(task: Task) -> tuple[Task, EpisodeMetrics | None, str | None]:
    """Run one task in a worker; an exception comes back as text (the main process reports)."""
    assert _STATE is not None
    try:
        return task, _STATE.run(task), None
    except Exception as exc:  # reported by the main process, which stops the evaluation
        return task, None, f"{type(exc).__name__}: {exc}"


# ---------------------------------------------------------------------------- files
def load_episodes(path: str | os.PathLike[str]) -> list[EpisodeMetrics]:
    """The episodes of an ``episodes.jsonl`` file; an incomplete LAST line is skipped.

    A malformed line elsewhere raises a ValueError naming the line.
    """
    return [metrics for metrics, _ in load_records(path)]


def _write_jsonl(
    path: Path, records: Sequence[EpisodeMetrics], prints: Mapping[tuple[str, str], dict[str, Any]]
) -> None:
    text = "".join(record_line(m, prints[(m.group, m.policy)]) + "\n" for m in records)
    write_text_atomic(path, text, make_parents=False)


def evaluation_fingerprints(
    groups: Sequence[ScenarioGroup],
    entries: Sequence[PolicyEntry],
    labels: Sequence[str],
    env_config: dict[str, Any],
) -> dict[tuple[str, str], dict[str, Any]]:
    """The fingerprint of the episodes of every (group, policy label)."""
    out = {}
    for entry, label in zip(entries, labels, strict=True):
        policy = entry.build()
        for group in groups:
            out[(group.name, label)] = episode_fingerprint(
                group, policy, env_config, _env_kwargs(env_config, policy)
            )
    return out


def _wanted(
    groups: Sequence[ScenarioGroup], labels: Sequence[str], config: EvaluationConfig
) -> Callable[[EpisodeMetrics], bool]:
    """Whether a record is an episode of this evaluation (group, scenario, policy, seed)."""
    sizes = {g.name: len(g.scenarios) for g in groups}

    def wanted(m: EpisodeMetrics) -> bool:
        n = sizes.get(m.group)
        return (
            n is not None
            and m.policy in labels
            and 0 <= m.episode < config.episodes
            and m.scenario_index == m.episode % n
            and m.seed == episode_seed(config.seed, m.group, m.scenario_index, m.episode)
        )

    return wanted


def _pending(
    tasks: Iterable[Task],
    done: Mapping[tuple[str, int, str, int], Any],
    groups: Sequence[ScenarioGroup],
    labels: Sequence[str],
) -> Iterator[Task]:
    """The tasks not in ``done`` (and those whose video is missing)."""
    for t in tasks:
        if (groups[t.group].name, t.scenario, labels[t.policy], t.episode) not in done or (
            t.video is not None and not Path(t.video).is_file()
        ):
            yield t


# ---------------------------------------------------------------------------- main loop
def run_evaluation(
    groups: Sequence[ScenarioGroup],
    entries: Sequence[PolicyEntry],
    config: EvaluationConfig,
    out_dir: str | os.PathLike[str],
    *,
    resume: bool = False,
    labels: Sequence[str] | None = None,
    backend: Backend | None = None,
) -> EvaluationResult:
    """Run every (scenario, policy, episode) and return the sorted episodes.

    Writes ``out_dir/episodes.jsonl`` as episodes finish (and videos under ``out_dir/videos``
    with ``config.video``). ``labels`` skips the validation of ``prepare_policies`` when the
    caller has done it. With ``resume``, the episodes of an earlier run of the same evaluation
    found in ``episodes.jsonl`` are kept and only the missing ones are run. On a failing
    episode the pool is stopped and an ``EvaluationError`` names the episode. ``backend`` runs
    the episodes elsewhere (``ray_backend.RayBackend``); default: ``config.workers`` local
    processes.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    groups = tuple(groups)
    entries = tuple(entries)
    if not groups:
        raise ValueError("give at least one scenario")
    if labels is None:
        labels = prepare_policies(entries, groups, config.env)
    labels = tuple(labels)
    path = out / EPISODES_FILE
    prints = evaluation_fingerprints(groups, entries, labels, config.env)
    done = (
        resumed_episodes(path, _wanted(groups, labels, config), prints)
        if resume and path.is_file()
        else {}
    )
    _write_jsonl(path, [done[k] for k in sorted(done)], prints)
    videos = (
        {(g.name, label): video_path(out, g.name, label) for g in groups for label in labels}
        if config.video
        else {}
    )
    total = len(groups) * len(labels) * config.episodes
    n_todo = (
        total
        - len(done)
        + sum((g, 0, label, 0) in done and not v.is_file() for (g, label), v in videos.items())
    )
    todo = _pending(iter_tasks(groups, labels, config, out), done, groups, labels)
    execute = _execute if backend is None else backend.execute
    finished = execute(todo, n_todo, groups, entries, labels, config)
    with _progress(config, total, total - n_todo) as bar:
        results = _record(finished, dict(done), path, prints, groups, labels, bar)
    episodes = [results[k] for k in sorted(results, key=_sort_key(groups, labels))]
    return EvaluationResult(groups, labels, config, episodes, out, path, videos)


def _record(
    finished: Generator[tuple[Task, EpisodeMetrics | None, str | None], None, None],
    results: dict[tuple[str, int, str, int], EpisodeMetrics],
    path: Path,
    prints: Mapping[tuple[str, str], dict[str, Any]],
    groups: Sequence[ScenarioGroup],
    labels: Sequence[str],
    bar: Any,
) -> dict[tuple[str, int, str, int], EpisodeMetrics]:
    """Append each finished episode to ``path`` (once) and into ``results``; a failed
    episode raises an ``EvaluationError`` naming it."""
    with open(path, "a", encoding="utf-8") as fh, closing(finished):
        # closing(): stops the pool at once on an error or Ctrl-C
        for task, metrics, error in finished:
            if error is not None or metrics is None:
                raise _episode_error(task, error, groups, labels, path, len(results))
            if metrics.key not in results:
                fh.write(record_line(metrics, prints[(metrics.group, metrics.policy)]) + "\n")
                fh.flush()
            results[metrics.key] = metrics
            bar.update(1)
    return results


def _sort_key(
    groups: Sequence[ScenarioGroup], labels: Sequence[str]
) -> Callable[[tuple[str, int, str, int]], tuple[int, int, int, int]]:
    g_index = {g.name: i for i, g in enumerate(groups)}
    p_index = {label: i for i, label in enumerate(labels)}
    return lambda k: (g_index[k[0]], k[1], p_index[k[2]], k[3])


def _episode_error(
    task: Task,
    error: str | None,
    groups: Sequence[ScenarioGroup],
    labels: Sequence[str],
    path: Path,
    finished: int,
) -> EvaluationError:
    group = groups[task.group]
    return EvaluationError(
        f"episode {task.episode} of policy {labels[task.policy]!r} on scenario "
        f"{short(group.scenarios[task.scenario].name)} (group {short(group.name)}, seed "
        f"{task.seed}) failed: {error}; the {finished} finished episodes are in {path}",
        path,
        finished,
    )


def _batches(tasks: Iterable[Task], size: int) -> Iterator[list[Task]]:
    it = iter(tasks)
    while batch := list(itertools.islice(it, size)):
        yield batch


def _execute(
    tasks: Iterable[Task],
    n_tasks: int,
    groups: tuple[ScenarioGroup, ...],
    entries: tuple[PolicyEntry, ...],
    labels: tuple[str, ...],
    config: EvaluationConfig,
) -> Generator[tuple[Task, EpisodeMetrics | None, str | None], None, None]:
    """Results of ``tasks`` as they finish (in this process, or on a pool of local workers:
    ``local_workers``; the tasks are handed out in batches, never all at once)."""
    global _STATE
    if n_tasks <= 0:
        return
    workers = local_workers(config.workers, n_tasks)
    if workers == 1:
        previous = _STATE
        _STATE = _Worker(groups, entries, labels, config.env)
        try:
            for task in tasks:
                yield _run_task(task)
        finally:
            _STATE.close()
            _STATE = previous
        return
    ctx = multiprocessing.get_context("spawn")
    pool = ctx.Pool(
        workers, initializer=_init_worker, initargs=(groups, entries, labels, config.env)
    )
    try:
        for batch in _batches(tasks, workers * _BATCH_PER_WORKER):
            yield from pool.imap_unordered(_run_task, batch, chunksize=1)
        pool.close()
    finally:
        pool.terminate()
        pool.join()


def _progress(config: EvaluationConfig, total: int, initial: int) -> Any:
    return progress_bar(
        total,
        "evaluate",
        unit="episode",
        enabled=config.progress,
        initial=initial,
        file=sys.stderr,
        dynamic_ncols=True,
    )
