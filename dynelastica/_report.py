"""Plain-text summaries of results: what ``dynelastica run`` prints, and ``dynelastica.summary`` for
scripts and notebooks. Missing values (NaN) are written as "not found", never dropped."""

from __future__ import annotations

import numpy as np

from ._dynamics.simulate import relative_imbalance
from ._resonance.sweep_record import peak
from ._results.dynamic import DynamicResult
from ._results.resonance import ResonanceResult
from ._results.static import StaticResult, StudyResult
from ._results.study import StudyRun
from ._status import Status

MHZ = 1e6 / (2 * np.pi)  # rad/ps → MHz


def _mhz(omega: float, width: int) -> str:
    return f"{omega * MHZ:{width}.4f}" if np.isfinite(omega) else f"{'not found':>{width}}"


def _resonance_table(result: ResonanceResult) -> list[str]:
    harmonic = result.harmonic
    head = f"{'amplitude nm':>12} {'frequency MHz':>14} {'B_eff/B':>9}"
    head += f" {'harmonic MHz':>13}" if harmonic is not None else ""
    head += f" {'damping ζ':>10}" if result.damping_ratio is not None else ""
    lines = [head + "  method"]
    for k, (a, w) in enumerate(zip(result.amplitude, result.angular_frequency, strict=False)):
        ratio = result.stiffness_ratio[k]
        row = f"{a:12.3f} {_mhz(w, 14)} " + (f"{ratio:9.5f}" if np.isfinite(ratio) else f"{'–':>9}")
        if harmonic is not None:
            row += " " + _mhz(harmonic.angular_frequency[k], 13)
        if result.damping_ratio is not None:
            row += f" {result.damping_ratio[k]:10.3e}"
        lines.append(row + f"  {result.point_method[k]}")
    return lines


def _resonance(result: ResonanceResult) -> list[str]:
    lines = [
        f"linear frequency {result.linear_angular_frequency * MHZ:.4f} MHz "
        f"(Euler–Bernoulli {result.euler_bernoulli * MHZ:.4f} MHz)"
        + (f"; method {result.method}" if result.method else "")
        + f"; {result.wall_time:.1f} s"
    ]
    if np.isfinite(result.rippling_amplitude):
        lines.append(f"rippling starts at a tip amplitude of {result.rippling_amplitude:.2f} nm (first mode)")
    if result.amplitude.size:
        lines += _resonance_table(result)
    if result.bias is not None:
        lines.append(f"{'bias nN/nm':>11} {'tip nm':>9} {'frequency MHz':>14}")
        for b, y, w in zip(result.bias, result.bias_deflection, result.bias_angular_frequency, strict=False):
            lines.append(f"{b:11.4g} {y:9.3f} {_mhz(w, 14)}")
    if result.sweep is not None:
        (wu, au), (wd, ad) = peak(result.sweep)
        lines.append(
            f"sweep peaks: up {wu * MHZ:.4f} MHz at {au:.3f} nm, down {wd * MHZ:.4f} MHz at {ad:.3f} nm"
        )
    return lines


def _dynamic(result: DynamicResult) -> list[str]:
    traj = result.trajectory
    out = traj.outputs
    lines = [
        f"{int(traj.steps)} steps of {result.dt:.4g} ps ({result.solver}) to t = "
        f"{float(traj.final_time):.6g} ps in {result.wall_time:.2f} s"
    ]
    if result.solver_reason:
        lines.append(f"solver: {result.solver_reason}")
    if len(traj.time):
        tolerance = result.scene.dynamic.energy_tolerance
        lines.append(
            f"energy audit: max |KE + U + D - W - E0| / max(KE + U) = {relative_imbalance(out):.3e} "
            f"(tolerance {tolerance:g})"
        )
    if result.modal_angular_frequency is not None:
        freqs = ", ".join(f"{w:.6g}" for w in result.modal_angular_frequency)
        mhz = ", ".join(f"{w * MHZ:.4g}" for w in result.modal_angular_frequency)
        lines.append(f"modal angular frequencies (rad/ps): {freqs}  [= {mhz} MHz]")
    if result.path is not None and result.static is not None and len(result.path["force"]):
        p, st = result.path, result.static
        n = len(p["force"])
        reference = np.asarray(st.deflection[:n])
        found = np.isfinite(reference)
        if found.any():
            peak_deflection = max(float(np.max(np.abs(reference[found]))), 1e-300)
            dev = np.max(np.abs(p["deflection"][found] - reference[found])) / peak_deflection
            where = "" if found.all() else f" (on the {int(found.sum())} of {n} path points it solves)"
            lines.append(
                f"path: largest deviation of the deflection from the static solution: {dev:.3e} of its "
                f"peak{where}"
            )
        else:
            lines.append("path: the static solution has no equilibrium at any path point: no deviation")
    return lines


def _study(result: StudyResult) -> list[str]:
    lines = [f"{'tube':>10} {'half-span nm':>12} {'nucleation δ/ℓ':>15} {'F/F_harm at end':>16}"]
    for e in result.entries:
        lines.append(
            f"{e.tube.name:>10} {e.half_span:12.1f} {e.nucleation_deflection / e.half_span:15.4f} "
            f"{e.force_ratio[-1]:16.4f}"
        )
    return lines


def _static(result: StaticResult) -> list[str]:
    sol, lines = result.solution, []
    if not len(sol.force):
        return lines
    if "moment" in sol.extras:  # a moment-controlled problem (uniform moment)
        k = int(np.argmax(np.abs(np.asarray(sol.extras["moment"]))))
        lines.append(
            f"largest moment {float(sol.extras['moment'][k]):.6g} aJ at mean curvature "
            f"{float(sol.extras['curvature'][k]):.6g} 1/nm"
        )
    else:
        k = int(np.argmax(np.abs(np.asarray(sol.force))))
        lines.append(
            f"largest force {float(sol.force[k]):.6g} nN at deflection {float(sol.deflection[k]):.6g} nm"
        )
    lines.append(f"largest rippled length {float(np.max(sol.rippled_length)):.6g} nm")
    return lines


_SUMMARIES = (
    (ResonanceResult, _resonance),
    (DynamicResult, _dynamic),
    (StudyResult, _study),
    (StaticResult, _static),
)


def _headline(result) -> str:
    """One lane's key numbers, on one line."""
    if result is None:
        return ""
    if isinstance(result, ResonanceResult) and result.amplitude.size:
        requested = result.scene.dynamic.resonance.amplitudes
        return "; ".join(
            f"{a:.3g} nm: {w * MHZ:.4f} MHz, B_eff/B {r:.5f}" if np.isfinite(w) else f"{q:g} nm: not found"
            for q, a, w, r in zip(
                requested, result.amplitude, result.angular_frequency, result.stiffness_ratio, strict=True
            )
        )
    lines = [line for line in summary(result)[1:] if not line.startswith("status:")]
    path = [line for line in lines if line.startswith("path:")]  # a dynamic path: its rate → 0 error
    return (path or lines or [""])[0]


def _study_run(run: StudyRun) -> list[str]:
    study = run.study
    axes = " × ".join(f"{a.key} ({len(a.values)})" for a in study.axes)
    lines = [
        (f"study {study.title!r}: " if study.title else "study: ")
        + f"{len(study)} lanes over {axes}, {study.combine}; {run.wall_time:.1f} s",
    ]
    widths = [max(len(key), *(len(_cell(c[key])) for c in study.coordinates)) for key in study.keys]
    lines.append(
        f"{'lane':>5}  "
        + "  ".join(f"{k:>{w}}" for k, w in zip(study.keys, widths, strict=True))
        + "  status"
    )
    for k, (status, result) in enumerate(zip(run.statuses, run.results, strict=True)):
        cells = "  ".join(
            f"{_cell(study.coordinates[k][key]):>{w}}" for key, w in zip(study.keys, widths, strict=True)
        )
        state = "pending" if status is None else status.value
        lines.append(f"{k:5d}  {cells}  {state:<11} {_headline(result)}".rstrip())
    if run.status is not Status.COMPLETE:
        lines.append(f"status: {run.status.value}: {run.message}")
    return lines


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, dict):
        return ",".join(f"{k}={v}" for k, v in value.items())
    return str(value)


def summary(result) -> list[str]:
    """The lines ``dynelastica run`` prints for ``result``: what was solved, the key numbers, and the
    status when it is not ``complete``. A :class:`StudyRun`: one row per lane (its coordinates,
    status and key numbers)."""
    if isinstance(result, StudyRun):
        return _study_run(result)
    scene = result.scene
    lines = [
        f"problem {scene.problem}, law {scene.law}, mode {scene.mode}"
        + (f", tube {scene.tube.name}" if scene.tube else "")
    ]
    for cls, lines_of in _SUMMARIES:
        if isinstance(result, cls):
            lines += lines_of(result)
            break
    if result.status is not Status.COMPLETE:
        lines.append(f"status: {result.status.value}: {result.message}")
    return lines
