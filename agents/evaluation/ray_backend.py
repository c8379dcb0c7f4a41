"""Run the evaluation's episodes as Ray tasks, on this machine or on a Ray cluster (extra ``ray``).

``RayBackend(address)`` is passed to ``run_evaluation(..., backend=...)`` (``dsbp evaluate
--backend ray [--address auto|HOST:PORT]``). Each episode is one Ray task; the tasks share one
read-only payload (scenario groups, policy entries, labels, env config) put once in Ray's object
store, and each Ray worker process caches its policies and envs between episodes exactly like a
local worker. An episode is a pure function of its task (see ``runner``), so the results are
identical to the local backend's for the same seeds on identical machines. Across different
CPUs, compiled kernels (NumPy/BLAS, numba, torch) may differ in the last bits of a float, which
an episode can amplify: compare such runs with a tolerance, not bit for bit.

Failures: a worker process or node that dies is retried by Ray (``max_retries`` times), and the
runner appends an episode to ``episodes.jsonl`` only if its key is not there yet, so a retried
episode is never counted twice. An exception raised by the episode itself (a policy bug) is
deterministic: it is not retried but reported, and stops the evaluation like the local backend.

Parallelism is the cluster's: ``EvaluationConfig.workers`` (the number of LOCAL processes, and
any cap on it) does not apply; at most ``max_in_flight`` tasks (default: 2 per cluster CPU) are
submitted at a time, so that stopping on an error or Ctrl-C cancels little work.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Generator, Iterable
from dataclasses import dataclass
from typing import Any

from agents.evaluation.metrics import EpisodeMetrics
from agents.evaluation.runner import EvaluationConfig, PolicyEntry, Task, _Worker
from agents.evaluation.scenarios import ScenarioGroup

try:  # the ray extra; without it, RayBackend() raises DependencyNotInstalled
    import ray
except ImportError:  # pragma: no cover - exercised where ray is missing
    ray = None

Result = tuple[Task, EpisodeMetrics | None, str | None]
_WORKER_ENV = {"OMP_NUM_THREADS": "1", "PYGAME_HIDE_SUPPORT_PROMPT": "1"}
# Per Ray worker process: the payload's state, keyed by the payload's object id.
_CACHE: dict[str, _Worker] = {}


def _require_ray() -> Any:
    if ray is None:
        from gymnasium.error import DependencyNotInstalled

        raise DependencyNotInstalled(
            "the ray backend needs Ray: pip install 'dsbp[ray]' (on every node of the cluster)"
        )
    return ray


def _run_remote(payload_key: str, payload: tuple[Any, ...], task: Task) -> Result:
    """Body of the Ray task: one episode on this worker's cached policies and envs."""
    for name, value in _WORKER_ENV.items():
        os.environ.setdefault(name, value)
    state = _CACHE.get(payload_key)
    if state is None:
        for old in _CACHE.values():  # a new evaluation: drop the previous one's envs
            old.close()
        _CACHE.clear()
        state = _CACHE[payload_key] = _Worker(*payload)
    try:
        return task, state.run(task), None
    except Exception as exc:  # deterministic: reported by the driver, not retried
        return task, None, f"{type(exc).__name__}: {exc}"


@dataclass(frozen=True)
class RayBackend:
    """Episodes as Ray tasks.

    ``address``: ``None`` starts a Ray instance on this machine (or uses the one this process
    already started with ``ray.init``); ``"auto"`` joins the running cluster this machine is part
    of (``ray start`` / ``RAY_ADDRESS``); ``"HOST:PORT"`` joins the cluster whose head listens
    there (``ray://HOST:PORT`` uses Ray Client). ``max_retries``: how often an episode whose
    worker died is run again. ``max_in_flight``: tasks submitted at a time (``None``: twice the
    cluster's CPUs).
    """

    address: str | None = None
    max_retries: int = 3
    max_in_flight: int | None = None

    def __post_init__(self) -> None:
        _require_ray()
        if self.address is not None and (
            not isinstance(self.address, str) or not self.address.strip()
        ):
            raise ValueError(f"address must be 'auto' or HOST:PORT, got {self.address!r}")
        for name, low in (("max_retries", 0), ("max_in_flight", 1)):
            value = getattr(self, name)
            if value is None and name == "max_in_flight":
                continue
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name} must be an int >= {low}, got {value!r}")

    def execute(
        self,
        tasks: Iterable[Task],
        n_tasks: int,
        groups: tuple[ScenarioGroup, ...],
        entries: tuple[PolicyEntry, ...],
        labels: tuple[str, ...],
        config: EvaluationConfig,
    ) -> Generator[Result, None, None]:
        """Results of the ``n_tasks`` tasks of ``tasks`` as they finish on the cluster."""
        if n_tasks <= 0:
            return
        r = _require_ray()
        started = self._connect(r)
        pending: dict[Any, Task] = {}
        try:
            payload = r.put((groups, entries, labels, dict(config.env)))
            remote = r.remote(max_retries=self.max_retries, retry_exceptions=False, num_cpus=1)(
                _run_remote
            )
            key = payload.hex()
            limit = self.max_in_flight or max(2, 2 * int(r.cluster_resources().get("CPU", 1)))
            queue = iter(tasks)
            for task in itertools.islice(queue, limit):
                pending[remote.remote(key, payload, task)] = task
            while pending:
                done, _ = r.wait(list(pending), num_returns=1)
                for ref in done:
                    task = pending.pop(ref)
                    for follow in itertools.islice(queue, 1):  # keep ``limit`` in flight
                        pending[remote.remote(key, payload, follow)] = follow
                    yield _fetch(r, ref, task, self.max_retries)
        finally:
            for ref in pending:
                r.cancel(ref, force=True)
            if started:
                r.shutdown()

    def _connect(self, r: Any) -> bool:
        """Initialise Ray unless this process already did; True if we started it here."""
        if r.is_initialized():
            return False
        kwargs: dict[str, Any] = {
            "runtime_env": {"env_vars": dict(_WORKER_ENV)},
            "log_to_driver": False,
        }
        if self.address is None:  # a new instance on this machine, on loopback only
            kwargs.update(address="local", include_dashboard=False, _node_ip_address="127.0.0.1")
        try:
            r.init(**{"address": self.address, **kwargs})
        except ConnectionError as exc:
            raise ValueError(
                f"cannot reach the Ray cluster at {self.address!r}: {exc} (start "
                "it with `ray start --head`, or give its HOST:PORT)"
            ) from None
        return True


def _fetch(r: Any, ref: Any, task: Task, retries: int) -> Result:
    """The result of one finished task; a failure there becomes the episode's error text."""
    try:
        return r.get(ref)
    except r.exceptions.RayTaskError as exc:  # e.g. the payload cannot be unpickled there
        cause = exc.cause if isinstance(exc.cause, BaseException) else exc
        return task, None, f"on the Ray worker: {type(cause).__name__}: {_first_line(cause)}"
    except r.exceptions.RayError as exc:  # the worker or its node died, beyond the retries
        return (
            task,
            None,
            (f"Ray worker lost after {retries} retries ({type(exc).__name__}: {_first_line(exc)})"),
        )


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
