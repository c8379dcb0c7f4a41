"""The runner: deterministic seeds, identical results with 1 and 2 workers, durable JSONL."""

from __future__ import annotations

import functools
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import imageio.v3 as iio
import pytest
from helpers.evaluation import make_flaky, make_straight, parallel_lanes

from agents.evaluation import (
    EvaluationConfig,
    EvaluationError,
    PolicyEntry,
    ScenarioGroup,
    episode_seed,
    load_episodes,
    resolve_scenario,
    run_evaluation,
)
from agents.evaluation.runner import EPISODES_FILE, make_tasks

ROOT = Path(__file__).resolve().parents[2]


def _groups() -> tuple[ScenarioGroup, ...]:
    return (
        resolve_scenario("narrow_passage"),
        ScenarioGroup("parallel_lanes", "parallel_lanes", (parallel_lanes(),)),
    )


def _det(episodes):
    return [m.deterministic_dict() for m in episodes]


def test_episode_seeds_are_deterministic_and_policy_independent(tmp_path: Path) -> None:
    assert episode_seed(0, "a", 0, 1) == episode_seed(0, "a", 0, 1)
    seeds = {
        episode_seed(s, g, i, e)
        for s in (0, 1)
        for g in ("a", "b")
        for i in (0, 1)
        for e in range(5)
    }
    assert len(seeds) == 2 * 2 * 2 * 5
    cfg = EvaluationConfig(episodes=3, seed=7)
    tasks = make_tasks(_groups(), ("p", "q"), cfg, tmp_path)
    by_policy = {}
    for t in tasks:
        by_policy.setdefault(t.policy, []).append((t.group, t.episode, t.seed))
    assert by_policy[0] == by_policy[1]  # every policy meets the same seeds
    assert len(tasks) == 2 * 2 * 3


def test_one_and_two_workers_give_identical_results(tmp_path: Path) -> None:
    entries = (
        PolicyEntry("naive"),
        PolicyEntry("random"),
        PolicyEntry(factory=make_straight, label="straight"),
    )
    runs = {}
    for workers in (1, 2):
        cfg = EvaluationConfig(
            episodes=3, seed=11, workers=workers, progress=False, env={"max_steps": 120}
        )
        res = run_evaluation(_groups(), entries, cfg, tmp_path / f"w{workers}")
        runs[workers] = res.episodes
        on_disk = sorted(_det(load_episodes(res.episodes_path)), key=json.dumps)
        assert on_disk == sorted(_det(res.episodes), key=json.dumps)
    assert len(runs[1]) == 2 * 3 * 3
    assert _det(runs[1]) == _det(runs[2])
    # the random policy really differs between episodes (the seeds reach it)
    rand = [m for m in runs[1] if m.policy == "random" and m.group == "narrow_passage"]
    assert len({m.episode_return for m in rand}) == 3


def test_failing_episode_stops_the_run_and_leaves_valid_records(tmp_path: Path) -> None:
    groups = (resolve_scenario("narrow_passage"),)
    cfg = EvaluationConfig(episodes=6, seed=2, progress=False)
    bad = episode_seed(2, "narrow_passage", 0, 4)
    flaky = PolicyEntry(factory=functools.partial(make_flaky, bad), label="flaky")
    with pytest.raises(EvaluationError, match=r"episode 4 of policy 'flaky'.*simulated"):
        run_evaluation(groups, (flaky,), cfg, tmp_path)
    records = load_episodes(tmp_path / EPISODES_FILE)
    assert [m.episode for m in records] == [0, 1, 2, 3]  # in order with one worker
    for line in (tmp_path / EPISODES_FILE).read_text().splitlines():
        json.loads(line)  # every line is a complete record
    # resume with the same policy, now healthy (same fingerprint): only episodes 4 and 5 run
    healthy = PolicyEntry(factory=functools.partial(make_flaky, -1), label="flaky")
    res = run_evaluation(groups, (healthy,), cfg, tmp_path, resume=True)
    assert [m.episode for m in res.episodes] == list(range(6))
    fresh = run_evaluation(groups, (healthy,), cfg, tmp_path / "fresh")
    assert _det(res.episodes) == _det(fresh.episodes)


def test_failure_in_a_worker_process_is_reported(tmp_path: Path) -> None:
    groups = (resolve_scenario("narrow_passage"),)
    cfg = EvaluationConfig(episodes=4, seed=0, workers=2, progress=False)
    bad = episode_seed(0, "narrow_passage", 0, 2)
    flaky = PolicyEntry(factory=functools.partial(make_flaky, bad), label="flaky")
    with pytest.raises(EvaluationError, match="episode 2 of policy 'flaky'"):
        run_evaluation(groups, (flaky,), cfg, tmp_path)
    assert not multiprocessing.active_children()  # the pool is stopped at once
    assert all(m.episode != 2 for m in load_episodes(tmp_path / EPISODES_FILE))


def test_killed_evaluation_leaves_valid_per_episode_records(tmp_path: Path) -> None:
    out = tmp_path / "eval"
    cmd = [
        sys.executable,
        "-m",
        "agents.cli",
        "evaluate",
        "--scenario",
        "intersection",
        "--policy",
        "random",
        "--episodes",
        "400",
        "--workers",
        "2",
        "--no-progress",
        "--out",
        str(out),
    ]
    env = {**os.environ, "PYGAME_HIDE_SUPPORT_PROMPT": "1"}
    proc = subprocess.Popen(
        cmd,
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    path = out / EPISODES_FILE
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            if path.is_file() and path.read_text().count("\n") >= 5:
                break
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.05)
        else:
            pytest.fail("the evaluation wrote no episodes in 90 s")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the main process and its pool workers
        proc.wait()
    records = load_episodes(path)
    assert 5 <= len(records) < 400
    assert len({m.episode for m in records}) == len(records)
    assert all(m.group == "intersection" and m.n_cars == 4 for m in records)


def test_load_episodes_skips_a_cut_last_line_only(tmp_path: Path) -> None:
    res = run_evaluation(
        (resolve_scenario("narrow_passage"),),
        (PolicyEntry("naive"),),
        EvaluationConfig(episodes=3, progress=False),
        tmp_path,
    )
    text = res.episodes_path.read_text()
    cut = tmp_path / "cut.jsonl"
    cut.write_text(text + text.splitlines()[0][:40])
    assert len(load_episodes(cut)) == 3
    bad = tmp_path / "bad.jsonl"
    bad.write_text("{not json}\n" + text)
    with pytest.raises(ValueError, match="line 1"):
        load_episodes(bad)


def test_video_of_the_first_episode_matches_its_metrics(tmp_path: Path) -> None:
    groups = (resolve_scenario("narrow_passage"),)
    entries = (PolicyEntry("naive"),)
    with_video = run_evaluation(
        groups, entries, EvaluationConfig(episodes=2, video=True, progress=False), tmp_path / "v"
    )
    plain = run_evaluation(
        groups, entries, EvaluationConfig(episodes=2, progress=False), tmp_path / "p"
    )
    assert _det(with_video.episodes) == _det(plain.episodes)
    video = with_video.videos[("narrow_passage", "naive")]
    assert video.name == "narrow_passage__naive.mp4"
    frames = iio.imread(video, index=None)
    assert frames.shape[0] == with_video.episodes[0].steps + 1
    assert frames.shape[3] == 3 and frames.std() > 0
