"""Report of the integrator study: CSV, Markdown table with the eigenvalue analysis, figure.

Only formatting and plotting here; the numbers come from
:func:`dsbp_env.studies.integrator_study.run_integrator_study`. Every file is written to a
temporary file and moved into place (``os.replace``), so a crash never leaves half a file.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from dsbp_env._util.atomic_io import save_figure_atomic, write_text_atomic
from dsbp_env.studies.integrator_study import (
    CSV_COLUMNS,
    IntegratorStudyResult,
    StudyRow,
)

CSV_NAME = "integrators.csv"
MARKDOWN_NAME = "integrators.md"
FIGURE_NAME = "yaw_rate_stability.png"

_LABELS = {
    "euler": "Euler forward",
    "backward_euler": "Euler backward",
    "trapezoidal": "Trapezoidal",
    "rk3": "Runge-Kutta 3 (Kutta)",
    "rk4": "Runge-Kutta 4",
    "rk6": "Runge-Kutta 6 (Butcher)",
    "dopri5": "Dormand-Prince 5 (fixed step)",
    "ab4": "Adams-Bashforth 4",
    "dopri5_adaptive": "Dormand-Prince 5(4) adaptive",
}


def csv_text(result: IntegratorStudyResult) -> str:
    """The CSV (one row per method and step, then the adaptive row)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(CSV_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for row in (*result.rows, result.adaptive):
        writer.writerow(row.as_csv())
    return buf.getvalue()


def _err(row: StudyRow) -> str:
    if not row.stable:
        return "diverged" if math.isinf(row.error) or row.error > 1e3 else f"{row.error:.2e} (div.)"
    return f"{row.error:.2e}"


def _ms(row: StudyRow) -> str:
    if math.isnan(row.time_s):
        return "—"
    return f"{row.time_s * 1e3:.2f} / {row.cpu_time_s * 1e3:.2f}"


def _hmax(value: float) -> str:
    return "none (A-stable)" if math.isinf(value) else f"{value:.3f}"


def _largest_stable(result: IntegratorStudyResult, method: str) -> str:
    hs = [r.h for r in result.rows if r.method == method]
    best = None
    for r in sorted((r for r in result.rows if r.method == method), key=lambda r: r.h):
        if not r.stable:
            break
        best = r.h
    if best is None:
        return "none"
    return f"{best:g} (all)" if best == max(hs) else f"{best:g}"


def _eigen_text(result: IntegratorStudyResult) -> str:
    lam = result.eigenvalues[np.argmax(result.eigenvalues.imag)]
    mag = abs(lam)
    zeta = -lam.real / mag if mag > 0 else 1.0
    if abs(lam.imag) > 0:
        return (
            f"{lam.real:.2f} ± {abs(lam.imag):.2f}i 1/s (|λ| = {mag:.2f} 1/s, damping "
            f"ratio {zeta:.2f})"
        )
    return ", ".join(f"{e.real:.2f}" for e in result.eigenvalues) + " 1/s"


def _measured_text(result: IntegratorStudyResult) -> str:
    """Where each method diverged on the step grid, and whether the linear theory agrees."""
    first_unstable = {
        m: min((r.h for r in result.rows if r.method == m and not r.stable), default=None)
        for m in result.config.methods
    }
    measured = "; ".join(
        f"{m} from h = {h:g} s" for m, h in first_unstable.items() if h is not None
    )
    agree = all(r.stable == r.linear_stable for r in result.rows)
    return f" Measured on the step grid, the solution diverges for {measured or 'no method'}" + (
        ", exactly where the linear theory predicts (every row's `stable` equals "
        "`linear_stable` in the CSV)."
        if agree
        else "; see `stable` vs `linear_stable` in the CSV for where theory and run differ."
    )


def _paper_claim_text(result: IntegratorStudyResult) -> str:
    """The comparison with the paper's claim (Euler, RK3, AB4 unstable at large steps)."""
    unstable_by_h: dict[float, list[str]] = {}
    for r in result.rows:
        if not r.stable:
            unstable_by_h.setdefault(r.h, []).append(r.method)
    claim_h = [
        h
        for h, ms in sorted(unstable_by_h.items())
        if {"euler", "rk3", "ab4"} <= set(ms) and "rk4" not in ms
    ]
    if not claim_h:
        return ""
    limits = result.stability_limits
    return (
        f" This confirms the paper's claim that Euler forward, RK3 and AB4 are unstable at "
        f"large steps while RK4 is good: at h = {claim_h[0]:g} s all three diverge and RK4 "
        "does not. It needs two qualifications. RK4 is good only up to its limit "
        f"{limits.get('rk4', math.nan):.3f} s (RK6 {limits.get('rk6', math.nan):.3f} s, "
        f"fixed-step Dormand-Prince {limits.get('dopri5', math.nan):.3f} s); beyond that "
        "every explicit method diverges. And AB4 is by far the most fragile (h_max = "
        f"{limits.get('ab4', math.nan):.4f} s): its stability region reaches only "
        "|hλ| ≈ 0.3 along the negative real axis, so it needs steps "
        f"{limits.get('euler', math.nan) / limits.get('ab4', math.nan):.1f} times smaller "
        "than Euler forward."
    )


def stability_paragraph(result: IntegratorStudyResult) -> str:
    """Which methods are unstable at large steps, and why, from the lateral eigenvalues."""
    cfg = result.config
    limits = result.stability_limits
    explicit = [m for m in cfg.methods if m not in ("backward_euler", "trapezoidal")]
    implicit = [m for m in cfg.methods if m in ("backward_euler", "trapezoidal")]
    lim_text = ", ".join(f"{m} {limits[m]:.3f} s" for m in explicit)
    parts = [
        f"**Why some methods blow up.** Above the kinematic blend speed the lateral states "
        f"(v_y, r) obey a linear system d(v_y, r)/dt = A (v_y, r) + b; at v_x = {cfg.speed:g} m/s "
        f"and δ = {cfg.steer:.4f} rad the eigenvalues of A "
        f"(`dsbp_env.vehicle.dynamics.lateral_jacobian`) are λ = {_eigen_text(result)}. (X, Y, "
        "θ only integrate these states and add eigenvalues 0, which every method handles.) A "
        "method is stable when its growth factor per step |R(hλ)| ≤ 1, where R is the "
        "stability polynomial of the Runge-Kutta tableau (for AB4, the largest root of its "
        "characteristic polynomial). Along this eigenvalue the explicit methods are stable "
        f"only for h ≤ h_max: {lim_text}."
    ]
    if implicit:
        parts.append(
            f" {' and '.join(implicit)} are A-stable (|R| < 1 for every Re(hλ) < 0), so they "
            "stay bounded at every step, at the price of a Newton solve per step and, for "
            "backward Euler, a first-order error."
        )
    parts.append(_measured_text(result))
    parts.append(_paper_claim_text(result))
    return "".join(parts)


def _severity(result: IntegratorStudyResult) -> str:
    cfg = result.config
    g = abs(cfg.speed * float(result.steady_lateral[1])) / 9.81
    limit = (
        f"exceeds the car's steer limit ({cfg.params.max_steer:g} rad) and "
        if abs(cfg.steer) > cfg.params.max_steer
        else ""
    )
    return (
        f"The steer {limit}gives a steady lateral acceleration v_x r of {g:.1f} g with linear "
        "tires, so this is a numerical stress test rather than a realistic manoeuvre."
    )


_ORDERS = {
    "euler": 1,
    "backward_euler": 1,
    "trapezoidal": 2,
    "rk3": 3,
    "rk4": 4,
    "rk6": 6,
    "dopri5": 5,
    "ab4": 4,
}


def _intro_lines(result: IntegratorStudyResult) -> list[str]:
    cfg = result.config
    return [
        "# Integrator study: error and computational time",
        "",
        f"Test of the paper: v_x = {cfg.speed:g} m/s, steer δ = {cfg.steer:.4f} rad held, start "
        f"from straight-line motion (v_y = r = 0), horizon {cfg.horizon:g} s. Error = maximum "
        "position error over the horizon against scipy `solve_ivp(DOP853, rtol=atol=1e-12)`; "
        f"time = median of {cfg.repeats} runs of one whole integration (one car, N = 1; fewer "
        f"runs once a row's runs took {cfg.time_budget:g} s). Steps that do not divide the "
        "horizon end with one shorter step; the CSV also has the process CPU time "
        "(`cpu_time_s`), which is less sensitive to other load on the machine. "
        + _severity(result),
        "",
        f"Machine: {result.machine}. Study wall time {result.seconds:.1f} s.",
        "",
    ]


def _paper_table_lines(result: IntegratorStudyResult) -> list[str]:
    """The paper's table: error and time per method at the table steps."""
    cfg = result.config
    ths = [h for h in cfg.table_steps if any(math.isclose(r.h, h) for r in result.rows)]
    header = ["Method", "order"]
    for h in ths:
        header += [f"error @ h={h:g} s [m]", f"time @ h={h:g} s, wall / CPU [ms]"]
    header += [f"RHS evals @ h={ths[0]:g} s"] if ths else []
    header += ["largest stable h on grid [s]", "linear h_max [s]"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for m in cfg.methods:
        cells = [_LABELS.get(m, m) + f" (`{m}`)", str(_ORDERS.get(m, ""))]
        for h in ths:
            row = result.row(m, h)
            cells += [_err(row), _ms(row)]
        cells += [str(result.row(m, ths[0]).rhs_evals)] if ths else []
        cells += [_largest_stable(result, m), _hmax(result.stability_limits[m])]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _error_grid_lines(result: IntegratorStudyResult) -> list[str]:
    """The adaptive row and the error of every method at every step."""
    a = result.adaptive
    lines = [
        "",
        f"Adaptive Dormand-Prince 5(4) (`integrate_adaptive`, {a.note.split(';')[0]}): "
        f"{a.n_steps} accepted steps, {a.rhs_evals} right-hand-side evaluations, error "
        f"{a.error:.2e} m, time {a.time_s * 1e3:.2f} ms.",
        "",
        "## Error [m] by step size",
        "",
        "`div.` marks a diverged solution (lateral transient grew).",
        "",
    ]
    hs = list(dict.fromkeys(r.h for r in result.rows))
    lines += ["| method | " + " | ".join(f"{h:g}" for h in hs) + " |", "|---|" + "---|" * len(hs)]
    for m in result.config.methods:
        cells = []
        for h in hs:
            r = result.row(m, h)
            cells.append(f"{r.error:.1e}" if r.stable else "div.")
        lines.append(f"| `{m}` | " + " | ".join(cells) + " |")
    return lines


def markdown_text(result: IntegratorStudyResult) -> str:
    """The paper's table (error and time per method) plus the error grid and the analysis."""
    lines = [*_intro_lines(result), *_paper_table_lines(result), *_error_grid_lines(result)]
    lines += ["", "## Stability", "", stability_paragraph(result), ""]
    if result.curves:
        fh = sorted({h for _, h in result.curves})
        lines += [
            f"![Yaw rate at h = {', '.join(f'{h:g}' for h in fh)} s]({FIGURE_NAME})",
            "",
        ]
    return "\n".join(lines)


_STYLES = ("--", "-", ":", "-.")
_CURVE_COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple")


def _plot_method(
    ax: Any,
    result: IntegratorStudyResult,
    method: str,
    steps: list[float],
    ylim: tuple[float, float],
) -> None:
    """One panel: the reference and the method's yaw rate at each figure step."""
    ref = result.reference
    ax.plot(ref.t, ref.r, color="black", lw=1.6, label="reference")
    for k, h in enumerate(steps):
        c = result.curves.get((method, h))
        if c is None:
            continue
        out = ~np.isfinite(c.r) | (c.r < ylim[0]) | (c.r > ylim[1])
        last = int(np.argmax(out)) if np.any(out) else c.r.size - 1
        shown = np.clip(np.where(np.isfinite(c.r[: last + 1]), c.r[: last + 1], ylim[1]), *ylim)
        label = f"h={h:g} s" + ("" if c.stable else " (diverged)")
        color = _CURVE_COLORS[k % 4]
        ax.plot(
            c.t[: last + 1],
            shown,
            _STYLES[k % 4],
            color=color,
            marker="o",
            ms=2.5,
            lw=1.2,
            label=label,
        )
        if np.any(out):  # the curve leaves the plot here: mark it and stop drawing
            ax.plot(c.t[last], shown[-1], "x", color=color, ms=10, mew=2.5)
    limit = result.stability_limits[method]
    limit_text = "A-stable" if math.isinf(limit) else f"h_max {limit:.3f} s"
    ax.set_title(f"{_LABELS.get(method, method)} ({limit_text})", fontsize=9)
    ax.set_ylim(*ylim)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")


def plot_yaw_rate(result: IntegratorStudyResult, path: str | Path) -> Path:
    """Yaw rate vs time for each method at the figure steps beside the reference (PNG)."""
    cfg = result.config
    methods = list(cfg.methods)
    ncol = min(4, len(methods))
    nrow = math.ceil(len(methods) / ncol)
    fig = Figure(figsize=(3.6 * ncol, 2.9 * nrow))
    axes = fig.subplots(nrow, ncol, sharex=True, sharey=True, squeeze=False)
    lo, hi = float(np.min(result.reference.r)), float(np.max(result.reference.r))
    span = max(hi - lo, 1e-6)
    ylim = (lo - 0.6 * span, hi + 0.6 * span)
    steps = sorted({h for _, h in result.curves})
    for ax, m in zip(axes.flat, methods, strict=False):
        _plot_method(ax, result, m, steps, ylim)
    for ax in axes.flat[len(methods) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    for ax in axes[:, 0]:
        ax.set_ylabel("yaw rate r [rad/s]")
    fig.suptitle(
        f"Stability test: yaw rate at v_x = {cfg.speed:g} m/s, δ = {cfg.steer:.3f} rad "
        "(× = curve leaves the plot: diverged)",
        fontsize=10,
    )
    fig.tight_layout()
    return save_figure_atomic(fig, path, format="png", dpi=100)


def write_integrator_report(result: IntegratorStudyResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``integrators.csv``, ``integrators.md`` and ``yaw_rate_stability.png`` atomically."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "csv": write_text_atomic(out / CSV_NAME, csv_text(result)),
        "markdown": write_text_atomic(out / MARKDOWN_NAME, markdown_text(result)),
        "figure": plot_yaw_rate(result, out / FIGURE_NAME),
    }
    return paths
