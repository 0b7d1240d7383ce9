"""``dynamics.solver = "auto"`` (the default): Verlet where it resolves the run, the implicit solver on
a slow load path, and a run whose step count exceeds max_steps refused before it starts."""

import numpy as np
import pytest
from catalogue import free_vibration

import dynelastica as d
from dynelastica._cli import main
from dynelastica._scene.run_dynamic import run_dynamic
from dynelastica._scene.toml import to_toml

TUBE = d.Tube.from_preset("20-walled")


def test_choice_follows_periods_and_step_cost():
    system = d.dynamic_beam(TUBE, "energetic", 150.0, 4)
    period = 2 * np.pi / float(d.transverse_modes(system.beam, count=1)[0][0])
    free = d.choose_solver(system, 1000 * period, load_path=False)
    assert free.name == "verlet" and free.dt == pytest.approx(d.stable_step(system), rel=1e-12)
    assert "no load path" in free.reason
    short = d.choose_solver(system, 19 * period, load_path=True)
    assert short.name == "verlet" and "not quasi-static" in short.reason
    slow = d.choose_solver(system, 21 * period, load_path=True)
    assert slow.name == "implicit" and slow.dt == pytest.approx(period / 40, rel=1e-6)
    # the Verlet step of 4 elements is 1/71 of T₁/40: over the 40× cost ratio of an implicit step
    assert slow.dt / free.dt > 40
    # one element: the Verlet step is large enough that Verlet costs less even on a slow path
    coarse = d.dynamic_beam(TUBE, "energetic", 150.0, 1)
    cheap = d.choose_solver(coarse, 100 * period, load_path=True)
    assert cheap.name == "verlet" and "cost less than the implicit" in cheap.reason


# a free vibration of the fuzz's structure (tests/test_fuzz.py): no load path
FREE = free_vibration(law="energetic", length=150.0, elements=2, amplitude=10.0, duration=2e3)


def test_free_vibration_runs_on_verlet():
    r = run_dynamic(d.parse_scene(FREE))
    assert r.status == "complete" and r.solver == "verlet" and "no load path" in r.solver_reason
    assert r.dt == pytest.approx(d.stable_step(d.dynamic_beam(TUBE, "energetic", 150.0, 2)), rel=1e-12)


def test_too_many_steps_are_refused_before_the_run(tmp_path, capsys):
    long = free_vibration(
        law="energetic", length=150.0, elements=2, duration=2e6, max_steps=100_000, solver="verlet"
    )
    scene = tmp_path / "long.toml"
    scene.write_text(to_toml(long))
    assert main(["run", str(scene), "-o", str(tmp_path / "long.h5")]) == 2
    error = capsys.readouterr().err
    assert "dynamics.max_steps = 100000" in error and "not started" in error
    assert 'solver = "implicit" would take' in error
    assert not (tmp_path / "long.h5").exists()
