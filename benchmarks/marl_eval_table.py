"""The planner-vs-RL tables of the README from several ``dsbp evaluate`` folders.

Each folder under ``benchmarks/results/marl/eval/`` is one ``dsbp evaluate`` run (its
command heads its ``summary.md``). This script joins their ``summary.csv`` and
``episodes.csv`` and prints, then writes to ``--out`` (``summary.md``, ``summary.csv``):

1. the full table: per scenario and policy the success rate with its 95 % Wilson interval,
   car success, collisions by kind, time-outs, makespan, the makespan against the expert's on
   the same episodes (mean ratio over the episodes both solved; episode seeds depend only on
   the evaluation seed, the scenario and the episode index, so the episodes are the same),
   minimum separation and compute per decision;
2. success by policy and scenario (the README table);
3. the training seeds of a model (``NAME_s0``, ``NAME_s1``, ...): mean and sample standard
   deviation of their success per scenario.

    python benchmarks/marl_eval_table.py [FOLDER ...] [--out benchmarks/results/marl/eval]

The machine lines are those of the evaluation runs (compute per decision depends on the load).
"""

from __future__ import annotations

import argparse
import csv
import io
import re
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from dsbp_env._util.atomic_io import write_text_atomic  # noqa: E402
from dsbp_env._util.machine_info import machine_summary  # noqa: E402

EVAL = ROOT / "benchmarks" / "results" / "marl" / "eval"
EXPERT = "dsbp"
ORDER = ("intersection", "obstacle_rich", "narrow_passage", "heldout2", "heldout4", "heldout8")
SEED = re.compile(r"^(?P<model>.+)_s(?P<seed>\d+)$")
# models shipped under a name without ``_sK`` before their other seeds were trained:
# name -> (model, training seed recorded in the model's config JSON)
UNSUFFIXED_SEEDS: dict[str, tuple[str, int]] = {"ppo_4car_vec": ("ppo_4car_vec", 0)}


def model_seed(stem: str) -> tuple[str, int] | None:
    """(model, training seed) of a policy's model name, or None when it names no seed."""
    if stem in UNSUFFIXED_SEEDS:
        return UNSUFFIXED_SEEDS[stem]
    m = SEED.match(stem)
    return (m["model"], int(m["seed"])) if m else None


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def load(folders: list[Path]) -> tuple[list[dict[str, str]], list[dict[str, str]], list[str]]:
    """(summary rows, episode rows, machine lines) of the folders; a (scenario, policy) cell
    in two folders is an error naming both."""
    summary: list[dict[str, str]] = []
    episodes: list[dict[str, str]] = []
    machines: list[str] = []
    seen: dict[tuple[str, str], Path] = {}
    for folder in folders:
        if not (folder / "summary.csv").is_file():
            raise SystemExit(f"{folder}: no summary.csv (is the evaluation finished?)")
        for row in _rows(folder / "summary.csv"):
            key = (row["scenario"], row["policy"])
            if key in seen:
                raise SystemExit(f"{key} is evaluated in both {seen[key]} and {folder}")
            seen[key] = folder
            summary.append(row)
        episodes += _rows(folder / "episodes.csv")
        md = (folder / "summary.md").read_text(encoding="utf-8").splitlines()
        machines += [
            f"{folder.name}: {ln[len('Machine: ') :]}" for ln in md if ln.startswith("Machine:")
        ]
    return summary, episodes, machines


def makespan_ratios(episodes: list[dict[str, str]]) -> dict[tuple[str, str], tuple[float, int]]:
    """(mean makespan / expert's, episodes) per (scenario, policy), over the episodes that
    both the policy and the expert solved."""
    expert = {
        (e["group"], e["episode"]): float(e["makespan_s"])
        for e in episodes
        if e["policy"] == EXPERT and e["success"] == "True"
    }
    ratios: dict[tuple[str, str], list[float]] = defaultdict(list)
    for e in episodes:
        ref = expert.get((e["group"], e["episode"]))
        if e["policy"] != EXPERT and e["success"] == "True" and ref:
            ratios[(e["group"], e["policy"])].append(float(e["makespan_s"]) / ref)
    return {k: (float(np.mean(v)), len(v)) for k, v in ratios.items()}


def pct(x: str | float) -> str:
    return f"{100 * float(x):.0f} %"


def success_cell(row: dict[str, str]) -> str:
    lo, hi = float(row["success_ci95_low"]), float(row["success_ci95_high"])
    return f"{pct(row['success_rate'])} [{100 * lo:.0f}, {100 * hi:.0f}]"


def full_table(summary: list[dict[str, str]], ratios: dict) -> list[str]:
    head = (
        "| scenario | policy | episodes | success [95 % CI] | car success | crash obst. / veh. / "
        "bound. | timeout | makespan [s] | makespan / expert's (episodes) | min sep. [m] | "
        "ms / decision |"
    )
    lines = [head, "|" + "---|" * 11]
    for r in summary:
        ratio = ratios.get((r["scenario"], r["policy"]))
        makespan = f"{float(r['makespan_s']):.1f}" if r["makespan_s"] else "–"
        lines.append(
            f"| {r['scenario']} | {r['policy']} | {r['episodes']} | {success_cell(r)} | "
            f"{pct(r['car_success_rate'])} | {pct(r['crash_obstacle_rate'])} / "
            f"{pct(r['crash_vehicle_rate'])} / {pct(r['crash_boundary_rate'])} | "
            f"{pct(r['timeout_rate'])} | {makespan} | "
            + (f"{ratio[0]:.2f} ({ratio[1]})" if ratio else "–")
            + f" | {float(r['min_separation_m']):.2f} | {float(r['compute_ms_per_decision']):.2f} |"
        )
    return lines


def pivot(summary: list[dict[str, str]]) -> list[str]:
    found = dict.fromkeys(r["scenario"] for r in summary)
    scenarios = [s for s in ORDER if s in found] + [s for s in found if s not in ORDER]
    policies = list(dict.fromkeys(r["policy"] for r in summary))
    cell = {(r["scenario"], r["policy"]): success_cell(r) for r in summary}
    lines = ["| policy | " + " | ".join(scenarios) + " |", "|---|" + "---|" * len(scenarios)]
    for p in policies:
        lines.append(f"| {p} | " + " | ".join(cell.get((s, p), "–") for s in scenarios) + " |")
    return lines


def seed_table(summary: list[dict[str, str]]) -> list[str]:
    """Mean and spread of the success over the training seeds of each model."""
    by_model: dict[tuple[str, str], dict[int, float]] = defaultdict(dict)
    for r in summary:
        found = model_seed(r["policy"].partition(":")[2])
        if found:
            by_model[(r["scenario"], found[0])][found[1]] = float(r["success_rate"])
    lines = [
        "| scenario | model | seeds | success per seed | mean ± std |",
        "|---|---|---|---|---|",
    ]
    for (scenario, model), rates in sorted(by_model.items()):
        if len(rates) < 2:
            continue
        seeds = sorted(rates)
        vals = np.array([rates[s] for s in seeds])
        lines.append(
            f"| {scenario} | {model} | {', '.join(map(str, seeds))} | "
            + ", ".join(pct(v) for v in vals)
            + f" | {100 * vals.mean():.0f} ± {100 * vals.std(ddof=1):.0f} % |"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="*", type=Path, help="evaluation folders (default: all)")
    ap.add_argument("--out", type=Path, default=EVAL, help="where summary.md/csv go")
    args = ap.parse_args(argv)
    folders = args.folders or sorted(p.parent for p in EVAL.glob("*/summary.csv"))
    summary, episodes, machines = load(folders)
    policies = list(dict.fromkeys(r["policy"] for r in summary))
    rank = {s: i for i, s in enumerate(ORDER)}
    summary.sort(key=lambda r: (rank.get(r["scenario"], len(ORDER)), policies.index(r["policy"])))
    ratios = makespan_ratios(episodes)
    text = [
        "# Planner vs RL: every evaluation folder joined",
        "",
        "    python benchmarks/marl_eval_table.py " + " ".join(str(f.name) for f in folders),
        "",
        f"Tables made on: {machine_summary()}.",
        "",
        "Evaluation runs (the command of each is in its summary.md):",
        "",
        *[f"- {m}" for m in machines],
        "",
        "## Success (all cars at goal) by policy and scenario",
        "",
        *pivot(summary),
        "",
        "## Training seeds",
        "",
        *seed_table(summary),
        "",
        "## Full table",
        "",
        *full_table(summary, ratios),
        "",
    ]
    print("\n".join(text))
    args.out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out / "summary.md", "\n".join(text))
    fields = [*summary[0], "makespan_vs_expert", "makespan_vs_expert_episodes"]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for r in summary:
        ratio = ratios.get((r["scenario"], r["policy"]))
        extra = (f"{ratio[0]:.4f}", ratio[1]) if ratio else ("", 0)
        writer.writerow({**r, **dict(zip(fields[-2:], extra, strict=True))})
    write_text_atomic(args.out / "summary.csv", buf.getvalue())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
