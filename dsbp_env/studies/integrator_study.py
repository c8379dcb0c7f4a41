"""The paper's integrator test (compute only): error, time and stability of every method.

The test (section "Integration method" of the paper): constant longitudinal speed 15 m/s,
steer pi/4 held, starting from straight-line motion (v_y = r = 0), horizon 3 s. Every method
runs at every step size; a step that does not divide the horizon (0.4 s) ends with one shorter
step (for ``ab4`` that last step is an RK4 step). The reference is scipy's
``solve_ivp(method="DOP853", rtol=1e-12, atol=1e-12)`` with dense output.

Per (method, h): ``error`` = max over the step times of the position error [m];
``time_s`` = median wall time of one whole integration over ``repeats`` runs (fewer once the
runs of one (method, h) took ``time_budget`` seconds: only the slowest small-step rows);
``stable`` = the solution stays finite and its lateral transient did not grow: above the
kinematic blend speed the lateral states obey the linear system
d(v_y, r)/dt = A (v_y, r) + b, and the modal amplitude of (v_y, r) minus the equilibrium
-A^{-1} b at the horizon is at most its initial value (``transient_growth <= 1``).
``amplification`` is the method's linear growth factor per step on A's eigenvalues, so
``linear_stable = amplification <= 1`` is the theory it is checked against.
Reports and figures live in :mod:`dsbp_env.studies.integrator_report`.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import OneOf, Real, instance, integer, items, real, validate_fields
from dsbp_env._util.machine_info import machine_summary
from dsbp_env.errors import ConfigError
from dsbp_env.integrators import (
    INTEGRATORS,
    ConvergenceError,
    amplification,
    get_integrator,
    march,
    solve_dopri5_adaptive,
    stability_limit,
    step_sequence,
    vehicle_rhs,
)
from dsbp_env.vehicle.dynamics import bicycle_dynamics, lateral_jacobian
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams

DEFAULT_STEPS: tuple[float, ...] = (
    0.001,
    0.002,
    0.005,
    0.01,
    0.02,
    0.05,
    0.1,
    0.2,
    0.25,
    0.3,
    0.4,
    0.5,
)
QUICK_STEPS: tuple[float, ...] = (0.01, 0.1, 0.25, 0.3, 0.5)
CSV_COLUMNS: tuple[str, ...] = (
    "method",
    "h",
    "error",
    "time_s",
    "stable",
    "cpu_time_s",
    "n_steps",
    "rhs_evals",
    "final_yaw_rate_error",
    "transient_growth",
    "amplification",
    "linear_stable",
    "note",
)


@dataclass(frozen=True)
class IntegratorStudyConfig:
    """Settings of the integrator study (units in comments)."""

    speed: float = real(15.0, lo=0.0, lo_open=True)  # v_x [m/s], held constant
    steer: float = real(math.pi / 4)  # delta [rad], held
    horizon: float = real(3.0, lo=0.0, lo_open=True)  # [s]
    steps: tuple[float, ...] = items(DEFAULT_STEPS, Real(), "step sizes")  # step sizes h [s]
    methods: tuple[str, ...] = items(INTEGRATORS, OneOf(INTEGRATORS), "integrator names")
    repeats: int = integer(5, lo=1)  # timed runs per (method, h); the median is reported
    time_budget: float = real(1.0, lo=0.0, lo_open=True)  # [s] stop repeating a (method, h)
    # once its runs took this long
    figure_steps: tuple[float, ...] = items((0.25, 0.3), Real(), "step sizes")  # large steps
    # drawn in the yaw-rate figure [s]
    table_steps: tuple[float, ...] = items((0.01, 0.1), Real(), "step sizes")  # representative
    # steps of the paper's table [s]
    adaptive_rtol: float = real(1e-6, lo=0.0, lo_open=True)  # tolerances of the adaptive
    # Dormand-Prince row
    adaptive_atol: float = real(1e-9, lo=0.0, lo_open=True)
    params: VehicleParams = instance(VehicleParams, lambda: DEFAULT_PARAMS)

    def __post_init__(self) -> None:
        validate_fields(self)
        if abs(self.steer) >= math.pi / 2:
            raise ConfigError(
                "IntegratorStudyConfig.steer must be finite with |steer| < pi/2, "
                f"got {self.steer!r}"
            )
        if self.speed <= self.params.kinematic_speed_high:
            raise ConfigError(
                f"IntegratorStudyConfig.speed must exceed the kinematic blend "
                f"({self.params.kinematic_speed_high} m/s) so the lateral dynamics are linear"
            )
        for name in ("steps", "figure_steps", "table_steps"):
            values = getattr(self, name)
            if not all(0 < h <= self.horizon for h in values):
                raise ConfigError(
                    f"IntegratorStudyConfig.{name} must be step sizes in (0, horizon], "
                    f"got {values!r}"
                )

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> IntegratorStudyConfig:
        """Build from a dict; unknown keys raise a ValueError naming them."""
        values = checked_config_dict(cls, data, noun="integrator-study setting")
        for name in ("steps", "methods", "figure_steps", "table_steps"):
            if name in values:
                values[name] = tuple(values[name])
        if isinstance(values.get("params"), dict):
            values["params"] = VehicleParams.from_dict(values["params"])
        return cls(**values)

    @classmethod
    def quick(cls, **overrides: Any) -> IntegratorStudyConfig:
        """A few steps and one repeat (seconds, for tests and ``--quick``)."""
        return cls.from_dict({"steps": QUICK_STEPS, "repeats": 1, **overrides})


@dataclass(frozen=True)
class StudyRow:
    """One (method, step) result; the CSV columns."""

    method: str
    h: float  # [s] nominal step (mean accepted step for the adaptive row)
    error: float  # max position error over the horizon [m] (inf if diverged/failed)
    time_s: float  # median wall time of one whole integration [s]
    cpu_time_s: float  # median process CPU time of the same runs [s] (less load-sensitive)
    stable: bool
    n_steps: int
    rhs_evals: int
    final_yaw_rate_error: float  # |r(T) - r_ref(T)| [rad/s]
    transient_growth: float  # modal amplitude of the lateral transient, end / start
    amplification: float  # linear growth factor per step on the lateral eigenvalue
    linear_stable: bool
    note: str = ""

    def as_csv(self) -> dict[str, str]:
        """The row as CSV strings (floats in repr precision)."""
        out: dict[str, str] = {}
        for name in CSV_COLUMNS:
            v = getattr(self, name)
            out[name] = (
                ("true" if v else "false")
                if isinstance(v, bool)
                else (repr(float(v)) if isinstance(v, float) else str(v))
            )
        return out


@dataclass(frozen=True)
class Curve:
    """A yaw-rate time series for the figure."""

    label: str
    h: float
    t: NDArray[np.float64]  # [s]
    r: NDArray[np.float64]  # yaw rate [rad/s] (may contain inf/NaN when diverged)
    stable: bool


@dataclass(frozen=True)
class IntegratorStudyResult:
    """Everything the report needs: rows, eigen-analysis, curves and the machine."""

    config: IntegratorStudyConfig
    rows: tuple[StudyRow, ...]
    adaptive: StudyRow
    eigenvalues: NDArray[np.complex128]  # of the lateral Jacobian at (speed, steer) [1/s]
    steady_lateral: NDArray[np.float64]  # equilibrium (v_y [m/s], r [rad/s])
    stability_limits: dict[str, float]  # linear h_max [s] per method over those eigenvalues
    reference: Curve
    curves: dict[tuple[str, float], Curve]  # (method, h) -> yaw-rate curve at figure steps
    machine: str
    seconds: float  # wall time of the whole study [s]

    def row(self, method: str, h: float) -> StudyRow:
        """The row for ``method`` at step ``h`` (KeyError if absent)."""
        for r in self.rows:
            if r.method == method and math.isclose(r.h, h):
                return r
        raise KeyError(f"no study row for method={method!r}, h={h}")


@dataclass(frozen=True)
class _Lateral:
    """The linear lateral subsystem d(v_y, r)/dt = A (v_y, r) + b at the study's inputs."""

    eigenvalues: NDArray[np.complex128]
    modes: NDArray[np.complex128]  # eigenvectors of A (columns)
    steady: NDArray[np.float64]  # equilibrium (v_y, r) = -A^{-1} b

    @classmethod
    def at(cls, config: IntegratorStudyConfig, x0: NDArray[np.float64]) -> _Lateral:
        a = lateral_jacobian(config.speed, config.steer, config.params)
        b = bicycle_dynamics(x0[None], config.steer, config.params)[0, 4:6]  # v_y = r = 0
        eig, modes = np.linalg.eig(a)
        return cls(eig.astype(np.complex128), modes.astype(np.complex128), -np.linalg.solve(a, b))

    def growth_per_step(self, method: str, h: float) -> float:
        """The method's largest linear amplification factor over the eigenvalues."""
        return max(amplification(method, h * lam) for lam in self.eigenvalues)

    def step_limit(self, method: str) -> float:
        """The method's linear stability limit h_max [s] (smallest over the eigenvalues)."""
        return min(stability_limit(method, lam) for lam in self.eigenvalues)

    def transient_growth(self, traj: NDArray[np.float64]) -> float:
        """Modal amplitude of the lateral transient at the end over that at the start."""
        if not np.all(np.isfinite(traj)):
            return math.inf
        w = np.linalg.solve(self.modes, (traj[:, 4:6] - self.steady).T.astype(np.complex128))
        amp = np.max(np.abs(w), axis=0)
        return float(amp[-1] / max(float(amp[0]), 1e-300))


def _reference(config: IntegratorStudyConfig, x0: NDArray[np.float64]) -> Callable[..., Any]:
    """Dense output ``sol(t) -> (6, M)`` of scipy's DOP853 at rtol = atol = 1e-12."""
    p, delta = config.params, config.steer

    def rhs(_t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        return bicycle_dynamics(y[None], delta, p)[0]

    sol = solve_ivp(
        rhs, (0.0, config.horizon), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True
    )
    if not sol.success:
        raise RuntimeError(f"reference solve_ivp failed: {sol.message}")
    return sol.sol


def _position_error(
    traj: NDArray[np.float64], t: NDArray[np.float64], ref: Callable[..., Any]
) -> float:
    """Max over the step times of the Euclidean position error [m] (inf if non-finite)."""
    with np.errstate(invalid="ignore", over="ignore"):
        err = np.hypot(*(traj[:, :2] - np.asarray(ref(t)).T[:, :2]).T)
    return float(np.max(err)) if np.all(np.isfinite(err)) else math.inf


def _timed(fn: Callable[[], Any]) -> tuple[tuple[float, float], Any]:
    """``((wall [s], process CPU [s]), fn())``."""
    start, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return (time.perf_counter() - start, time.process_time() - cpu), out


@dataclass(frozen=True)
class _Context:
    config: IntegratorStudyConfig
    x0: NDArray[np.float64]
    ref: Callable[..., Any]
    lateral: _Lateral

    def row(
        self,
        method: str,
        h: float,
        traj: NDArray[np.float64] | None,
        t: NDArray[np.float64],
        times: list[tuple[float, float]],
        n_steps: int,
        rhs_evals: int,
        growth: float,
        note: str,
    ) -> StudyRow:
        if traj is None:  # Newton failure
            return StudyRow(
                method=method,
                h=float(h),
                error=math.inf,
                time_s=math.nan,
                cpu_time_s=math.nan,
                stable=False,
                n_steps=n_steps,
                rhs_evals=rhs_evals,
                final_yaw_rate_error=math.inf,
                transient_growth=math.inf,
                amplification=float(growth),
                linear_stable=bool(growth <= 1.0),
                note=note,
            )
        transient = self.lateral.transient_growth(traj)
        stable = transient <= 1.0
        if not stable and not note:
            note = "diverged" if np.all(np.isfinite(traj)) else "diverged (non-finite)"
        r_err = abs(float(traj[-1, 5]) - float(np.asarray(self.ref(t[-1]))[5]))
        return StudyRow(
            method=method,
            h=float(h),
            error=_position_error(traj, t, self.ref),
            time_s=float(statistics.median(w for w, _ in times)),
            cpu_time_s=float(statistics.median(c for _, c in times)),
            stable=stable,
            n_steps=n_steps,
            rhs_evals=rhs_evals,
            final_yaw_rate_error=r_err if math.isfinite(r_err) else math.inf,
            transient_growth=transient,
            amplification=float(growth),
            linear_stable=bool(growth <= 1.0) if not math.isnan(growth) else stable,
            note=note,
        )


def _run_method(ctx: _Context, method: str, h: float) -> tuple[StudyRow, Curve]:
    config = ctx.config
    f = vehicle_rhs(np.array([config.steer]), config.params)
    steps = step_sequence(h, config.horizon)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    times: list[tuple[float, float]] = []
    traj: NDArray[np.float64] | None = None
    note, rhs_evals = "", 0
    for _ in range(config.repeats):
        integrator = get_integrator(method)
        try:
            elapsed, out = _timed(lambda i=integrator: march(i, f, ctx.x0[None], steps, True))
        except ConvergenceError as exc:
            note = f"newton failed: {exc}".replace(",", ";")
            traj = None
            break
        times.append(elapsed)
        if traj is None:
            traj, rhs_evals = out[:, 0, :], integrator.rhs_evaluations
        if sum(w for w, _ in times) >= config.time_budget:
            break
    growth = ctx.lateral.growth_per_step(method, h)
    row = ctx.row(method, h, traj, t, times, len(steps), rhs_evals, growth, note)
    r = np.full(t.size, np.nan) if traj is None else traj[:, 5].copy()
    return row, Curve(method, float(h), t, r, row.stable)


def _run_adaptive(ctx: _Context) -> StudyRow:
    config = ctx.config
    times: list[tuple[float, float]] = []
    res = None
    for _ in range(config.repeats):
        elapsed, res = _timed(
            lambda: solve_dopri5_adaptive(
                ctx.x0[None],
                config.steer,
                config.horizon,
                config.params,
                rtol=config.adaptive_rtol,
                atol=config.adaptive_atol,
            )
        )
        times.append(elapsed)
    assert res is not None
    note = (
        f"rtol={config.adaptive_rtol:g} atol={config.adaptive_atol:g}; {res.n_rejected} "
        "rejected; h = mean accepted step"
    )
    return ctx.row(
        "dopri5_adaptive",
        config.horizon / res.n_accepted,
        res.states[:, 0, :],
        res.t,
        times,
        res.n_accepted,
        res.n_rhs,
        math.nan,
        note,
    )


def run_integrator_study(
    config: IntegratorStudyConfig | None = None,
    progress: Callable[[str], None] | None = print,
) -> IntegratorStudyResult:
    """Run the study; ``progress`` receives one line per method (``None`` for silence)."""
    config = config or IntegratorStudyConfig()
    say = progress or (lambda _msg: None)
    start = time.perf_counter()
    x0 = np.array([0.0, 0.0, 0.0, config.speed, 0.0, 0.0])
    ctx = _Context(config, x0, _reference(config, x0), _Lateral.at(config, x0))
    limits = {m: ctx.lateral.step_limit(m) for m in config.methods}
    rows: list[StudyRow] = []
    curves: dict[tuple[str, float], Curve] = {}
    for k, method in enumerate(config.methods, 1):
        t0 = time.perf_counter()
        method_rows = []
        for h in config.steps:
            row, curve = _run_method(ctx, method, h)
            method_rows.append(row)
            if any(math.isclose(h, fh) for fh in config.figure_steps):
                curves[(method, float(h))] = curve
        for h in config.figure_steps:
            if (method, float(h)) not in curves:
                curves[(method, float(h))] = _run_method(ctx, method, h)[1]
        rows.extend(method_rows)
        unstable = [f"{r.h:g}" for r in method_rows if not r.stable]
        say(
            f"[{k}/{len(config.methods)}] {method:<15s} {len(method_rows)} steps in "
            f"{time.perf_counter() - t0:5.2f} s; h_max(theory) = {limits[method]:.3g} s; "
            f"unstable at h = {', '.join(unstable) or 'none'}"
        )
    adaptive = _run_adaptive(ctx)
    say(
        f"[+] dopri5_adaptive: {adaptive.n_steps} accepted steps, error {adaptive.error:.2e} m, "
        f"{adaptive.time_s * 1e3:.1f} ms"
    )
    t_ref = np.linspace(0.0, config.horizon, 601)
    ref_curve = Curve("reference (DOP853)", 0.0, t_ref, np.asarray(ctx.ref(t_ref))[5], True)
    return IntegratorStudyResult(
        config=config,
        rows=tuple(rows),
        adaptive=adaptive,
        eigenvalues=ctx.lateral.eigenvalues,
        steady_lateral=ctx.lateral.steady,
        stability_limits=limits,
        reference=ref_curve,
        curves=curves,
        machine=machine_summary(),
        seconds=time.perf_counter() - start,
    )
