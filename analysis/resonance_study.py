"""Resonance study (docs/resonance.md §5): backbones of cantilevered 10-, 20-, 30-, 40-walled tubes
(L = 200 nm, 8 elements) for the harmonic, energetic, frictional and viscous laws; the effective
modulus E_eff = E·B_eff/B against diameter at a fixed A/L next to the trend of Poncharal et al.
(Science 283, 1999); small-oscillation frequency against a static bias force; Q = 1/(2ζ) against
amplitude for the dissipative laws.

Every law is ONE vmapped ring-down batch over all tubes × amplitudes (one compilation; the tubes
share the mesh, hence the equinox tree structure): each lane has its own tube, initial mode state,
Verlet step (the tube's stable step) and duration (``PERIODS`` of its own mode-1 period).

    .venv/bin/python analysis/resonance_study.py            # run (about 10 min on 2 cores) and plot
    .venv/bin/python analysis/resonance_study.py --plot-only
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np

import dynelastica as d
from dynelastica.resonance import ring_down_tubes, rippling_amplitude

ROOT = pathlib.Path(__file__).resolve().parent.parent
RESULTS = ROOT / "analysis" / "results" / "resonance_study.json"
FIGURES = ROOT / "docs" / "figures"

TUBES = ("10-walled", "20-walled", "30-walled", "40-walled")
LAWS = ("harmonic", "energetic", "frictional", "viscous")
LENGTH = 200.0  # nm
ELEMENTS = 8
#: tip amplitudes as fractions of L
RELATIVE = {
    "harmonic": (0.02, 0.05, 0.08, 0.1, 0.12, 0.15, 0.2),
    "energetic": (0.02, 0.05, 0.08, 0.1, 0.12, 0.15, 0.2),
    "frictional": (0.02, 0.05, 0.08, 0.1, 0.12, 0.15, 0.2),
    "viscous": (0.05, 0.1, 0.15, 0.2),  # fewer: 3.4 s per lane-period warm (40-walled), ~10x energetic
}
#: mode-1 periods per run (ring_down needs >= 3 upward crossings)
PERIODS = {"harmonic": 4.0, "energetic": 5.0, "frictional": 5.0, "viscous": 6.0}
CYCLES = 2  # dissipative laws: the first two cycles
#: the fixed relative amplitude of the effective-modulus figure (docs/resonance.md §5)
FIXED = 0.1
#: bias forces as fractions of w_0 = 2 M_0 / L², the uniform force whose static root moment is M_0
BIAS_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 0.9, 1.0, 1.05, 1.1, 1.2, 1.4)
VISCOUS_ETA = 1.0  # aJ·ps/nm²

TEMPLATE = """title = "resonance study, {tube}, {law}"
mode = "dynamic"
problem = "cantilever"
law = "{law}"

[tube]
preset = "{tube}"

[geometry]
length = {length}

[discretisation]
elements = {elements}

[resonance]
{resonance}
{kinetics}"""


def scene_text(tube: str, law: str, resonance: str) -> str:
    kinetics = f'[kinetics]\neta = {VISCOUS_ETA}\nthresholds = "none"\n' if law == "viscous" else ""
    return TEMPLATE.format(
        tube=tube, law=law, length=LENGTH, elements=ELEMENTS, resonance=resonance, kinetics=kinetics
    )


def system_of(tube: str, law: str):
    """The cantilever of the study (``LENGTH``, ``ELEMENTS``) of preset ``tube`` under ``law``."""
    parameters = {"eta": VISCOUS_ETA, "thresholds": "none"} if law == "viscous" else None
    return d.dynamic_beam(d.Tube.from_preset(tube), law, LENGTH, ELEMENTS, parameters=parameters)


def law_batch(law: str, tubes=TUBES, relative=None) -> dict:
    """One vmapped ring-down (``ring_down_tubes``) over all ``tubes`` × amplitudes of ``law``: each
    tube with its own stable step and run length (``PERIODS`` of its own mode 1)."""
    rel = np.asarray(RELATIVE[law] if relative is None else relative)
    periods = PERIODS[law]
    systems = [system_of(tube, law) for tube in tubes]
    start = time.perf_counter()
    curves = ring_down_tubes(systems, rel * LENGTH, periods=periods, cycles=CYCLES)
    wall = time.perf_counter() - start
    out = {"relative_amplitude": rel.tolist(), "periods": periods, "wall_time": wall, "tubes": {}}
    for tube, system, c in zip(tubes, systems, curves, strict=True):
        out["tubes"][tube] = {
            "amplitude": c.amplitude.tolist(),
            "angular_frequency": c.angular_frequency.tolist(),
            "damping_ratio": c.damping_ratio.tolist(),
            "spread": c.spread.tolist(),
            "linear_angular_frequency": c.linear_angular_frequency,
            "rippling_amplitude": rippling_amplitude(system),
        }
    print(f"{law}: {len(tubes) * rel.size} lanes, {wall:.1f} s (compile included)", flush=True)
    return out


def bias_study() -> dict:
    out = {"fractions": list(BIAS_FRACTIONS), "tubes": {}}
    for tube in TUBES:
        res = {}
        for law in ("harmonic", "energetic"):
            m0 = float(d.PhaseTransformingBending.from_tube(d.Tube.from_preset(tube)).maxwell_moment)
            w0 = 2 * m0 / LENGTH**2
            biases = [f * w0 for f in BIAS_FRACTIONS]
            text = scene_text(tube, law, f'method = "modal"\nbiases = {json.dumps(biases)}')
            try:
                r = d.solve_scene(d.parse_scene(text))
            except d.SolverError as err:  # reported in docs/resonance.md §5
                res[law] = {"error": str(err), "w0": w0}
                print(f"bias {tube} {law}: {err}", flush=True)
                continue
            res[law] = {
                "bias": r.bias.tolist(),
                "angular_frequency": r.bias_angular_frequency.tolist(),
                "deflection": r.bias_deflection.tolist(),
                "linear_angular_frequency": r.linear_angular_frequency,
                "w0": w0,
                "status": r.status,
                "wall_time": r.wall_time,
            }
            print(
                f"bias {tube} {law} ({r.wall_time:.1f} s, {r.status}): "
                + " ".join(f"{w * 1e6 / (2 * np.pi):.1f}" for w in r.bias_angular_frequency)
                + " MHz",
                flush=True,
            )
        out["tubes"][tube] = res
        print(f"bias {tube}: done", flush=True)
    return out


def load() -> dict:
    return json.loads(RESULTS.read_text()) if RESULTS.exists() else {}


def dump(data: dict) -> None:
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(data, indent=1, allow_nan=True))


def stiffness_ratio(data: dict, law: str, tube: str) -> tuple[np.ndarray, np.ndarray]:
    """(A/L, B_eff/B = (ω/ω_harmonic)²), ω_harmonic interpolated at the measured amplitude."""
    h = data["laws"]["harmonic"]["tubes"][tube]
    t = data["laws"][law]["tubes"][tube]
    a = np.asarray(t["amplitude"], dtype=float)
    wh = np.interp(
        a, np.asarray(h["amplitude"], dtype=float), np.asarray(h["angular_frequency"], dtype=float)
    )
    return a / LENGTH, (np.asarray(t["angular_frequency"], dtype=float) / wh) ** 2


def effective_modulus(data: dict, law: str, fixed: float = FIXED) -> dict:
    """E·B_eff/B at A/L = ``fixed`` (linear interpolation in the measured A/L) per tube, GPa."""
    out = {}
    for tube in TUBES:
        if tube not in data["laws"].get(law, {}).get("tubes", {}):
            continue
        x, ratio = stiffness_ratio(data, law, tube)
        ok = np.isfinite(ratio)
        r = float(np.interp(fixed, x[ok], ratio[ok]))
        e = d.Tube.from_preset(tube).young_modulus_solid
        out[tube] = {
            "diameter": d.Tube.from_preset(tube).diameter,
            "ratio": r,
            "E": float(e),
            "E_eff": r * float(e),
        }
    return out


def plot(data: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    FIGURES.mkdir(parents=True, exist_ok=True)
    laws = [law for law in LAWS if law in data.get("laws", {})]
    colours = dict(zip(TUBES, ("C0", "C1", "C2", "C3"), strict=True))
    styles = {"harmonic": ":", "energetic": "-", "frictional": "--", "viscous": "-."}
    markers = {"harmonic": ".", "energetic": "o", "frictional": "s", "viscous": "^"}

    # backbones
    fig, axes = plt.subplots(1, 4, figsize=(15, 4), sharey=True)
    for ax, tube in zip(axes, TUBES, strict=True):
        for law in laws:
            if tube not in data["laws"][law]["tubes"]:
                continue
            t = data["laws"][law]["tubes"][tube]
            a = np.asarray(t["amplitude"], dtype=float) / LENGTH
            w = np.asarray(t["angular_frequency"], dtype=float) / t["linear_angular_frequency"]
            ax.plot(a, w, styles[law], marker=markers[law], ms=4, label=law)
        ar = data["laws"]["energetic"]["tubes"][tube]["rippling_amplitude"] / LENGTH
        ax.axvline(ar, color="0.6", lw=0.8)
        ax.set_title(f"{tube} (D = {d.Tube.from_preset(tube).diameter:g} nm)")
        ax.set_xlabel("tip amplitude A/L")
    axes[0].set_ylabel("ω/ω₁")
    axes[0].legend(fontsize=8)
    fig.suptitle("Backbones, cantilever L = 200 nm, 8 elements (grey: rippling amplitude, energetic)")
    fig.tight_layout()
    fig.savefig(FIGURES / "resonance_backbones.png", dpi=120)
    plt.close(fig)

    # effective modulus against diameter
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    dd = np.linspace(5, 40, 100)
    # approximate reading of Poncharal et al.'s reported trend (not data): ~1 TPa below ~12 nm,
    # falling to ~0.1 TPa near 40 nm; a log-linear band, factor 1.5 either side
    trend = np.where(dd < 12, 1000.0, 1000.0 * 10 ** (-(dd - 12) / 28))
    ax.fill_between(dd, trend / 1.5, trend * 1.5, color="0.85", label="Poncharal et al. 1999, approx. trend")
    ax.plot(dd, trend, color="0.5", lw=1)
    for law in ("energetic", "frictional", "viscous"):
        if law not in laws:
            continue
        em = effective_modulus(data, law)
        ax.plot(
            [v["diameter"] for v in em.values()],
            [v["E_eff"] for v in em.values()],
            styles[law],
            marker=markers[law],
            label=f"{law}, A/L = {FIXED}",
        )
    em = effective_modulus(data, "energetic")
    ax.plot(
        [v["diameter"] for v in em.values()],
        [v["E"] for v in em.values()],
        "k:",
        marker=".",
        label="E (no rippling)",
    )
    ax.set_yscale("log")
    ax.set_xlabel("diameter, nm")
    ax.set_ylabel("E_eff = E·B_eff/B, GPa")
    ax.set_title("Effective Young's modulus from the frequency")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(FIGURES / "resonance_effective_modulus.png", dpi=120)
    plt.close(fig)

    # bias
    if "bias" in data:
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        for tube in TUBES:
            for law in ("harmonic", "energetic"):
                b = data["bias"]["tubes"][tube][law]
                if "error" in b:
                    continue
                ax.plot(
                    np.asarray(b["bias"]) / b["w0"],
                    np.asarray(b["angular_frequency"]) / b["linear_angular_frequency"],
                    styles[law],
                    marker=markers[law],
                    color=colours[tube],
                    label=f"{tube}, {law}",
                )
        ax.set_xlabel("static uniform force w / w₀   (w₀ = 2M₀/L²: root moment M₀)")
        ax.set_ylabel("small-oscillation ω / ω₁")
        ax.set_title("Frequency against a static bias (DC + small AC)")
        ax.legend(fontsize=7, ncol=2)
        fig.tight_layout()
        fig.savefig(FIGURES / "resonance_bias.png", dpi=120)
        plt.close(fig)

    # quality factor
    dis = [law for law in ("frictional", "viscous") if law in laws]
    if dis:
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        for law in dis:
            for tube in data["laws"][law]["tubes"]:
                t = data["laws"][law]["tubes"][tube]
                a = np.asarray(t["amplitude"], dtype=float) / LENGTH
                z = np.asarray(t["damping_ratio"], dtype=float)
                ok = z > 1e-6
                ax.plot(
                    a[ok],
                    1 / (2 * z[ok]),
                    styles[law],
                    marker=markers[law],
                    color=colours[tube],
                    label=f"{tube}, {law}",
                )
        ax.set_yscale("log")
        ax.set_xlabel("tip amplitude A/L (first two cycles)")
        ax.set_ylabel("Q = 1/(2ζ)")
        ax.set_title("Quality factor (no viscous damping: Q is infinite below rippling)")
        ax.legend(fontsize=7, ncol=2)
        fig.tight_layout()
        fig.savefig(FIGURES / "resonance_quality.png", dpi=120)
        plt.close(fig)


def table(data: dict) -> None:
    for law in [x for x in LAWS if x in data.get("laws", {}) and x != "harmonic"]:
        print(f"\n{law}: B_eff/B = (ω/ω_harmonic)² at A/L = {data['laws'][law]['relative_amplitude']}")
        for tube in data["laws"][law]["tubes"]:
            x, r = stiffness_ratio(data, law, tube)
            z = np.asarray(data["laws"][law]["tubes"][tube]["damping_ratio"], dtype=float)
            ar = data["laws"][law]["tubes"][tube]["rippling_amplitude"] / LENGTH
            print(
                f"  {tube} (A_r/L {ar:.3f}): "
                + " ".join(f"{v:.4f}" for v in r)
                + (
                    ""
                    if law == "energetic"
                    else "   Q: " + " ".join(f"{1 / (2 * v):.3g}" if v > 1e-6 else "inf" for v in z)
                )
            )
        em = effective_modulus(data, law)
        print(
            "  E_eff at A/L = 0.1: "
            + ", ".join(f"{k} {v['ratio']:.3f} ({v['E_eff']:.0f} GPa)" for k, v in em.items())
        )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--plot-only", action="store_true")
    parser.add_argument("--laws", nargs="*", default=list(LAWS))
    parser.add_argument("--no-bias", action="store_true")
    parser.add_argument("--bias-only", action="store_true")
    parser.add_argument("--tubes", nargs="*", default=list(TUBES))
    parser.add_argument("--relative", nargs="*", type=float, default=None)
    args = parser.parse_args()
    data = load()
    if not args.plot_only:
        data.setdefault("laws", {})
        data["setup"] = {
            "length": LENGTH,
            "elements": ELEMENTS,
            "viscous_eta": VISCOUS_ETA,
            "cycles": CYCLES,
            "fixed": FIXED,
        }
        for law in [] if args.bias_only else args.laws:
            data["laws"][law] = law_batch(law, tuple(args.tubes), args.relative)
            dump(data)
        if not args.no_bias:
            data["bias"] = bias_study()
            dump(data)
    table(data)
    plot(data)


if __name__ == "__main__":
    main()
