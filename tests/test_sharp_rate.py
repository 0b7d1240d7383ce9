"""The sharp boundary of a rate-dependent law: f1 = φ(ṡ1) by BDF2 in the step (implicit_sharp.py).

One compiled step (the viscous law, 6 elements, the cantilever cycle of test_kinetics_dynamics.py
over 1e4 ps) serves every run here: Δt and η are values, not structure.
"""

from __future__ import annotations

import functools

import jax
import numpy as np
import pytest
from test_kinetics_dynamics import SCENE, audit

import dynelastica as d
from dynelastica._scene.run_dynamic import run_dynamic
from kinetics import UserLaw, Viscous

TUBE = d.Tube.from_preset("20-walled")


@functools.cache
def viscous(eta: float, dt: float):
    text = SCENE.format(law="viscous", duration=1e4).replace("dt = 31.25", f"dt = {dt}")
    text = text.replace("saves = 41", 'saves = 41\nboundaries = "sharp"')
    return run_dynamic(d.parse_scene(text + f"\n[kinetics]\neta = {eta}\n"))


def test_a_viscous_boundary_closes_its_audit_and_converges_at_second_order_in_time():
    runs = {dt: viscous(30.0, dt) for dt in (31.25, 15.625, 7.8125)}
    for r in runs.values():
        assert r.status == d.Status.COMPLETE
        assert audit(r) < 1e-9  # measured ≤ 2.4e-13 (3.6e-7 aJ a step with Newton's matrix reused)
        out = r.trajectory.outputs
        booked = np.asarray(out["phase_dissipated"])
        # D = φ(ṡ) Δs ≥ 0 a step
        assert np.all(np.diff(booked) >= 0.0) and booked[-1] > 1.0
    rippled = {dt: np.asarray(r.path["rippled_length"]) for dt, r in runs.items()}
    coarse, fine = rippled[31.25] - rippled[15.625], rippled[15.625] - rippled[7.8125]
    # inside the clamp element (before the boundary first reaches the node at h = 25 nm) the rippled
    # length converges at order 2: measured 8.9e-3 → 2.2e-3 nm (a ratio of 4.0; 3.9 at the next Δt);
    # backward Euler gave 4.9e-2 → 2.5e-2 (order 1), and the boundary that waited on a node for the
    # rest of the step an error of order 1 after it (scratch runs, docs/benchmarks.md)
    inside = (rippled[7.8125] > 0) & (rippled[7.8125] < 25.0) & (np.arange(coarse.size) < 20)
    assert inside.sum() >= 5
    assert np.max(np.abs(coarse[inside])) > 3.0 * np.max(np.abs(fine[inside]))
    # past the node crossings the order is lower and not clean (docs/benchmarks.md): measured
    # 0.049 → 0.023 → 0.0062 nm over the whole cycle
    assert np.max(np.abs(fine)) < 0.035


def test_a_viscous_boundary_converges_as_the_drag_vanishes():
    """η → 0 is the energetic law (f = 0 at the boundary): the runs settle as η falls (how close
    they come to the energetic run itself: docs/benchmarks.md)."""
    runs = {eta: viscous(eta, 31.25) for eta in (3.0, 0.3, 0.03)}
    assert all(r.status == d.Status.COMPLETE and audit(r) < 1e-9 for r in runs.values())

    def apart(a, b):
        return [np.max(np.abs(np.asarray(runs[a].path[k]) - np.asarray(runs[b].path[k]))) for k in FIELDS]

    # measured in a scratch run (rippled length, deflection, nm): 3 → 0.3: 4.31, 0.426; 0.3 → 0.03:
    # 0.549, 0.052 (0.03 → 0.003: 0.137, 0.011; from the energetic sharp boundary of the same run
    # at η = 0.03: 0.22, 0.010, docs/benchmarks.md)
    for big, small in zip(apart(3.0, 0.3), apart(0.3, 0.03), strict=True):
        assert small < 0.25 * big


FIELDS = ("rippled_length", "deflection")


class _InnerThresholds(Viscous):
    """A viscous drag over thresholds inside the wells' own (a drag that does act at a sharp boundary)."""

    def static_driving_forces(self, bending):
        return 0.5 * bending.min_driving_force, 0.5 * bending.max_driving_force


def test_sharp_rate_dependent_laws_with_other_thresholds_than_the_wells_keep_the_cells():
    # the wells' own thresholds (viscous, "frictional") move a sharp boundary as the frictional law
    # (test_sharp.py); thresholds inside them are not implemented
    with pytest.raises(d.DynelasticaError, match="without thresholds"):
        d.dynamic_beam(TUBE, _InnerThresholds(1.0), 200.0, 4, boundaries="sharp")
    # thresholds traced (a system built under jit) cannot be checked: refused, not taken for 0
    with pytest.raises(d.DynelasticaError, match="traced"):
        jax.jit(
            lambda eta: d.dynamic_beam(TUBE, _InnerThresholds(eta), 200.0, 4, boundaries="sharp").damping
        )(1.0)
    # while constant ones (the literal 0 of the threshold-free laws) are taken under jit too
    for law in (Viscous, lambda eta: UserLaw(drag=lambda v: eta * v)):
        built = jax.jit(
            lambda eta, law=law: d.dynamic_beam(TUBE, law(eta), 200.0, 4, boundaries="sharp").damping
        )
        assert float(built(1.0)) == 0.0
