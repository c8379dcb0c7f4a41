"""The Ray backend of the evaluation: same results as local, resume, retried dead workers, and a
two-node cluster on loopback driven through ``dsbp evaluate --backend ray --address``."""

from __future__ import annotations

import functools
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from helpers.evaluation import make_dying, make_named_naive, make_straight, parallel_lanes

from agents.cli import main
from agents.evaluation import (
    EvaluationConfig,
    PolicyEntry,
    ScenarioGroup,
    episode_seed,
    load_episodes,
    resolve_scenario,
    run_evaluation,
)
from agents.evaluation.runner import EPISODES_FILE

ray = pytest.importorskip("ray")
from agents.evaluation.ray_backend import RayBackend  # noqa: E402 (needs ray)

HELPERS = str(Path(__file__).resolve().parents[1])  # tests/: helpers.evaluation, for Ray
ROOT = Path(__file__).resolve().parents[2]
RAY_ENV = {"RAY_USAGE_STATS_ENABLED": "0", "PYGAME_HIDE_SUPPORT_PROMPT": "1"}


@pytest.fixture(scope="module")
def local_cluster() -> Iterator[None]:
    """A Ray instance of 2 CPUs in this process, shut down after the module."""
    os.environ.update(RAY_ENV)
    ray.init(
        address="local",
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        _node_ip_address="127.0.0.1",
        runtime_env={"env_vars": {"PYTHONPATH": HELPERS, "OMP_NUM_THREADS": "1"}},
    )
    try:
        yield
    finally:
        ray.shutdown()


def _det(episodes):
    return [m.deterministic_dict() for m in episodes]


def _jsonl_keys(path: Path) -> list[tuple]:
    return [m.key for m in load_episodes(path)]


def test_ray_gives_the_local_results_and_resumes(local_cluster: None, tmp_path: Path) -> None:
    groups = (
        resolve_scenario("narrow_passage"),
        ScenarioGroup("parallel_lanes", "parallel_lanes", (parallel_lanes(),)),
    )
    entries = (
        PolicyEntry("naive"),
        PolicyEntry("random"),
        PolicyEntry(factory=make_straight, label="straight"),
    )
    cfg = EvaluationConfig(episodes=3, seed=11, progress=False, env={"max_steps": 120})
    local = run_evaluation(groups, entries, cfg, tmp_path / "local")
    remote = run_evaluation(groups, entries, cfg, tmp_path / "ray", backend=RayBackend())
    assert len(remote.episodes) == 2 * 3 * 3
    assert _det(remote.episodes) == _det(local.episodes)
    keys = _jsonl_keys(remote.episodes_path)
    assert sorted(keys) == sorted(m.key for m in local.episodes)  # each episode once
    # a run cut off after 5 episodes (and a half-written line), resumed on Ray
    cut = tmp_path / "cut"
    cut.mkdir()
    lines = (tmp_path / "local" / EPISODES_FILE).read_text().splitlines()
    (cut / EPISODES_FILE).write_text("\n".join(lines[:5]) + "\n" + lines[5][:30])
    resumed = run_evaluation(groups, entries, cfg, cut, resume=True, backend=RayBackend())
    assert _det(resumed.episodes) == _det(local.episodes)
    assert sorted(_jsonl_keys(cut / EPISODES_FILE)) == sorted(keys)


def test_a_dead_worker_is_retried_and_counted_once(local_cluster: None, tmp_path: Path) -> None:
    groups = (resolve_scenario("narrow_passage"),)
    cfg = EvaluationConfig(episodes=4, seed=3, progress=False)
    bad = episode_seed(3, "narrow_passage", 0, 2)
    marker = tmp_path / "crashed"
    dying = PolicyEntry(factory=functools.partial(make_dying, bad, str(marker)), label="dying")
    res = run_evaluation(groups, (dying,), cfg, tmp_path / "ray", backend=RayBackend(max_retries=2))
    assert marker.is_file()  # a worker process really died on episode 2
    assert [m.episode for m in res.episodes] == [0, 1, 2, 3]
    assert sorted(k[3] for k in _jsonl_keys(res.episodes_path)) == [0, 1, 2, 3]
    healthy = PolicyEntry(factory=functools.partial(make_named_naive, "dying"), label="dying")
    local = run_evaluation(groups, (healthy,), cfg, tmp_path / "local")
    assert _det(res.episodes) == _det(local.episodes)


def test_a_worker_that_always_dies_is_an_error(local_cluster: None, tmp_path: Path) -> None:
    from agents.evaluation import EvaluationError

    groups = (resolve_scenario("narrow_passage"),)
    cfg = EvaluationConfig(episodes=2, seed=3, progress=False)
    bad = episode_seed(3, "narrow_passage", 0, 1)
    dying = PolicyEntry(factory=functools.partial(make_dying, bad, ""), label="dying")  # always
    with pytest.raises(EvaluationError, match=r"episode 1 of policy 'dying'.*Ray worker lost"):
        run_evaluation(groups, (dying,), cfg, tmp_path / "ray", backend=RayBackend(max_retries=1))
    assert [m.episode for m in load_episodes(tmp_path / "ray" / EPISODES_FILE)] == [0]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--address", "auto"], "--address is for --backend ray"),
        (["--backend", "ray", "--workers", "2"], "--workers is for --backend local"),
    ],
)
def test_backend_options_are_checked(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, argv: list[str], needle: str
) -> None:
    code = main(
        [
            "evaluate",
            "--no-progress",
            "--scenario",
            "narrow_passage",
            "--policy",
            "naive",
            "--out",
            str(tmp_path),
            *argv,
        ]
    )
    assert code == 2
    assert needle in capsys.readouterr().err


# ---------------------------------------------------------------------------- two nodes
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start_node(args: list[str], temp_dir: str, log: Path) -> subprocess.Popen:
    """``ray start --block`` in its own process group (its processes die with it)."""
    cmd = [
        str(Path(sys.executable).with_name("ray")),
        "start",
        "--block",
        "--num-cpus=1",
        "--node-ip-address=127.0.0.1",
        f"--temp-dir={temp_dir}",
        f"--dashboard-agent-listen-port={_free_port()}",
        f"--dashboard-agent-grpc-port={_free_port()}",
        f"--metrics-export-port={_free_port()}",
        f"--runtime-env-agent-port={_free_port()}",
        "--disable-usage-stats",
        *args,
    ]
    env = {**os.environ, **RAY_ENV}
    env.pop("RAY_ADDRESS", None)
    with open(log, "ab") as fh:
        return subprocess.Popen(
            cmd, env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True
        )


def _stop(proc: subprocess.Popen) -> None:
    """Stop one node we started: its process group, SIGTERM then SIGKILL."""
    for sig, wait in ((signal.SIGTERM, 15), (signal.SIGKILL, 10)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            continue


_NODES = """
import sys, time, ray
ray.init(address=sys.argv[1], log_to_driver=False)
deadline = time.monotonic() + 60
while time.monotonic() < deadline:
    alive = [n for n in ray.nodes() if n["Alive"] and n["Resources"].get("CPU")]
    if len(alive) == 2:
        print(len(alive), int(ray.cluster_resources()["CPU"]))
        break
    time.sleep(0.5)
"""


def test_two_node_cluster_on_loopback(tmp_path: Path) -> None:
    port = _free_port()
    address = f"127.0.0.1:{port}"
    temp = tempfile.mkdtemp(prefix="dsbpray")  # short: Ray's socket paths have a length limit
    log = tmp_path / "ray.log"
    nodes = []
    env = {**os.environ, **RAY_ENV}
    env.pop("RAY_ADDRESS", None)
    try:
        nodes.append(
            _start_node(
                [
                    "--head",
                    f"--port={port}",
                    "--include-dashboard=false",
                    f"--ray-client-server-port={_free_port()}",
                ],
                f"{temp}/head",
                log,
            )
        )
        nodes.append(_start_node([f"--address={address}"], f"{temp}/worker", log))
        probe = subprocess.run(
            [sys.executable, "-c", _NODES, address],
            env=env,
            capture_output=True,
            text=True,
            timeout=150,
        )
        assert probe.stdout.split() == ["2", "2"], (
            probe.stdout,
            probe.stderr[-2000:],
            log.read_text()[-2000:],
        )
        common = [
            "-m",
            "agents.cli",
            "evaluate",
            "--scenario",
            "narrow_passage",
            "--policy",
            "naive",
            "--policy",
            "random",
            "--episodes",
            "3",
            "--seed",
            "5",
            "--no-figures",
            "--json",
        ]
        on_ray = subprocess.run(
            [
                sys.executable,
                *common,
                "--out",
                str(tmp_path / "ray"),
                "--backend",
                "ray",
                "--address",
                address,
            ],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            timeout=240,
        )
        assert on_ray.returncode == 0, on_ray.stderr[-3000:]
        assert "evaluate" in on_ray.stderr  # the progress bar, as episodes finish
    finally:
        for proc in reversed(nodes):
            _stop(proc)
        shutil.rmtree(temp, ignore_errors=True)
    local = run_evaluation(
        (resolve_scenario("narrow_passage"),),
        (PolicyEntry("naive"), PolicyEntry("random")),
        EvaluationConfig(episodes=3, seed=5, progress=False),
        tmp_path / "local",
    )
    remote = load_episodes(tmp_path / "ray" / EPISODES_FILE)
    assert sorted(json.dumps(d, sort_keys=True) for d in _det(remote)) == sorted(
        json.dumps(d, sort_keys=True) for d in _det(local.episodes)
    )
