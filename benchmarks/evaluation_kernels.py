"""How far evaluation results move when the CPU's vector kernels change (not a timed test).

A Ray cluster of different machines runs NumPy and torch with the kernels of each machine's
CPU (AVX-512, AVX2 or plain SSE), which may round the last bit of a float differently. This
script emulates that on one machine: it runs the same ``dsbp evaluate`` with NumPy restricted to
its x86-64-v2 (SSE4.2) kernels (``NPY_DISABLE_CPU_FEATURES``), with torch restricted to
non-AVX kernels (``ATEN_CPU_CAPABILITY=default``, MKL at SSE4.2, oneDNN at SSE4.1) and with
both, and compares every
episode with the run on this CPU's own kernels: how many episodes differ at all, how many
change outcome (a car's goal / crash / timeout), and the largest difference of a return and of
a path length. It prints the table and the machine.

    python benchmarks/evaluation_kernels.py [--episodes 20]
        [--out benchmarks/results/evaluation/kernels.md]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from agents.evaluation.runner import load_episodes  # noqa: E402
from dsbp_env._util.atomic_io import write_text_atomic  # noqa: E402
from dsbp_env._util.machine_info import machine_summary  # noqa: E402

NUMPY_V2 = {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"}
TORCH_DEFAULT = {
    "ATEN_CPU_CAPABILITY": "default",
    "MKL_ENABLE_INSTRUCTIONS": "SSE4_2",
    "ONEDNN_MAX_CPU_ISA": "SSE41",
}
VARIANTS: dict[str, dict[str, str]] = {
    "this CPU's kernels": {},
    "NumPy x86-64-v2 kernels": NUMPY_V2,
    "torch SSE4 kernels (ATen, MKL, oneDNN)": TORCH_DEFAULT,
    "both": {**NUMPY_V2, **TORCH_DEFAULT},
}
POLICIES = ("ppo", "naive", "random")


def run_variant(env_vars: dict[str, str], episodes: int, out: Path) -> list[Any]:
    """``dsbp evaluate`` in a subprocess with ``env_vars``; its episodes."""
    cmd = [
        sys.executable,
        "-m",
        "agents.cli",
        "evaluate",
        "--scenario",
        f"procedural:{episodes}",
        "--scenario",
        "intersection",
        "--env",
        "start_jitter_xy=1.0",
        "--episodes",
        str(episodes),
        "--seed",
        "0",
        "--no-figures",
        "--no-progress",
        "--out",
        str(out),
    ]
    for p in POLICIES:
        cmd += ["--policy", p]
    env = {**os.environ, "PYGAME_HIDE_SUPPORT_PROMPT": "1", **env_vars}
    subprocess.run(cmd, cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)
    return load_episodes(out / "episodes.jsonl")


def _max_diff(a: Any, b: Any) -> float:
    pairs = [(x, y) for x, y in zip(a, b, strict=True) if x is not None and y is not None]
    return max((abs(x - y) for x, y in pairs), default=0.0)


def compare(reference: list[Any], other: list[Any]) -> dict[str, float]:
    """Episodes that differ, outcomes that differ, and the largest return / path differences."""
    ref = {m.key: m for m in reference}
    differ = outcome = 0
    d_return = d_path = d_same = 0.0
    for m in other:
        r = ref[m.key]
        differ += int(m.deterministic_dict() != r.deterministic_dict())
        outcome += int(m.outcomes != r.outcomes)
        d_return = max(d_return, _max_diff(m.returns, r.returns))
        d_path = max(d_path, _max_diff(m.path_length_m, r.path_length_m))
        if m.outcomes == r.outcomes:
            d_same = max(d_same, _max_diff(m.returns, r.returns))
    return {
        "episodes": len(other),
        "differ": differ,
        "outcome": outcome,
        "return": d_return,
        "same": d_same,
        "path": d_path,
    }


def table(rows: dict[str, dict[str, float]]) -> str:
    """The comparison as a Markdown table."""
    lines = [
        "| kernels | episodes | episodes not bit-identical | outcome changed | "
        "max return difference | same, where the outcome is unchanged | "
        "max path-length difference [m] |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        lines.append(
            f"| {name} | {r['episodes']} | {r['differ']} | {r['outcome']} | "
            f"{r['return']:.3g} | {r['same']:.3g} | {r['path']:.3g} |"
        )
    return "\n".join(lines) + "\n"


def main() -> int:
    """Run every variant and print the comparison with the machine line."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=20, help="per scenario group and policy")
    p.add_argument("--out", default=None, help="also write the Markdown here")
    args = p.parse_args()
    if args.episodes < 1:
        raise SystemExit("--episodes must be >= 1")
    with tempfile.TemporaryDirectory() as tmp:
        runs = {
            name: run_variant(v, args.episodes, Path(tmp) / str(i))
            for i, (name, v) in enumerate(VARIANTS.items())
        }
    reference = runs["this CPU's kernels"]
    rows = {name: compare(reference, eps) for name, eps in runs.items()}
    text = (
        f"`python benchmarks/evaluation_kernels.py --episodes {args.episodes}`: procedural:"
        f"{args.episodes} and intersection (start jitter 1 m), policies "
        f"{', '.join(POLICIES)}, seed 0\n\n{table(rows)}\n{machine_summary()}\n"
    )
    print(text, end="")
    if args.out:
        write_text_atomic(Path(args.out), text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
