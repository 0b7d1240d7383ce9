"""No silent wrong result: the reproductions of issue 12, one test each (docs/scenes.md, "Status and
exit codes"; docs/dynamics.md §4.1).

D is the issue's dynamic harmonic free vibration (1000 nm, mode 1) on 4 elements instead of 8, to
keep compilation short; S is the static energetic cantilever.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from catalogue import free_vibration, study_result

import dynelastica as d
from dynelastica._cli import main
from dynelastica._scene.toml import to_toml
from dynelastica._status import worst


def write(tmp_path, scene: dict, name: str = "scene.toml"):
    path = tmp_path / name
    path.write_text(to_toml(scene), encoding="utf-8")
    return path


# 1. a blown-up run is never "complete"
def test_a_verlet_step_beyond_the_stability_limit_is_refused(tmp_path, capsys):
    with pytest.raises(d.DynelasticaError, match=r"dynamics.dt = 1000 ps exceeds the stability limit"):
        d.solve_scene(d.parse_scene(free_vibration(dt=1000.0)))
    out = tmp_path / "out.h5"
    assert main(["run", str(write(tmp_path, free_vibration(dt=1000.0))), "-o", str(out)]) == 2
    assert "allow_unstable_step" in capsys.readouterr().err and not out.exists()


def test_a_forced_unstable_step_stops_as_diverged_and_keeps_its_prefix(tmp_path):
    result = d.solve_scene(d.parse_scene(free_vibration(dt=1000.0, allow_unstable_step=True, saves=21)))
    assert result.status == "diverged" and result.status.exit_code == 1
    assert "t = " in result.message and "(step " in result.message and "stability limit" in result.message
    reached = float(result.trajectory.final_time)
    assert 0 < reached < 2e4
    path = d.save(result, tmp_path / "diverged.h5")
    with h5py.File(path) as f:
        assert f.attrs["status"] == "diverged" and "t = " in f.attrs["status_message"]
        time_saved = f["time"][:]
        assert 1 <= len(time_saved) < 21 and time_saved[-1] <= reached
        for name in ("kinetic", "elastic", "balance"):
            assert np.all(np.isfinite(f["energy"][name][:]))
        assert np.all(np.isfinite(f["tip/displacement"][:]))


# 2. NaN reference data is "incomplete", and the summary measures on the points that solve
def test_a_static_reference_with_unsolved_points_makes_the_run_incomplete():
    scene = {
        "problem": "cantilever",
        "law": "energetic",
        "mode": "dynamic",
        "tube": {"preset": "20-walled"},
        "geometry": {"length": 150.0, "load_at": 112.0},
        "discretisation": {"elements": 3},
        "dynamics": {"duration": 5e3, "progress": False},
        "path": {"force": [0.0, 400.0, 0.0], "points": 5},
        "output": {"figures": False},
    }
    result = d.solve_scene(d.parse_scene(scene))
    unsolved = int(np.sum(~np.isfinite(np.asarray(result.static.deflection))))
    assert unsolved > 0  # far beyond the slope limit of the static Monge form
    # the dynamic run itself is inaccurate here (400 nN snaps the 3-element tube); the scene's status
    # is the worse of the run's and the reference's, and the message names both
    assert result.status == worst(result.trajectory.status, d.Status.INCOMPLETE)
    assert (
        f"{unsolved} of 11 path points" in result.message and "static (rate → 0) reference" in result.message
    )
    (deviation,) = [line for line in d.summary(result) if line.startswith("path:")]
    assert "nan" not in deviation.lower() and "path points it solves" in deviation


# 4. a large energy error is "inaccurate"; the remedy (a smaller step) converges at second order
def test_a_large_energy_error_is_inaccurate_and_halving_the_step_reduces_it_fourfold(tmp_path):
    scene = free_vibration(duration=1e4)
    scene["initial"]["tip_amplitude"] = 800.0
    coarse = d.solve_scene(d.parse_scene(scene))
    audit = coarse.trajectory.relative_imbalance
    assert coarse.status == "inaccurate" and f"{audit:.3g}" in coarse.message and "dt" in coarse.message
    assert audit > d.ENERGY_TOLERANCE  # measured 0.122
    path = d.save(coarse, tmp_path / "coarse.h5")
    with h5py.File(path) as f:
        assert f["energy"].attrs["relative_imbalance"] == pytest.approx(audit)
        assert f["energy"].attrs["tolerance"] == d.ENERGY_TOLERANCE
    assert "tolerance 0.001" in "\n".join(d.summary(coarse))
    scene["dynamics"]["dt"] = 0.5 * coarse.dt
    fine = d.solve_scene(d.parse_scene(scene))
    ratio = audit / fine.trajectory.relative_imbalance
    assert 3.0 < ratio < 6.0  # Verlet is second order: 4 expected, measured 4.85 (0.122 → 0.0252)


# 3. Ctrl-C stops a dynamic run within about a second and writes what it computed
def test_ctrl_c_interrupts_a_dynamic_run_and_writes_its_prefix(tmp_path):
    # 6.7e7 Verlet steps: more than the default max_steps (a run refused before it starts), so raised
    scene = free_vibration(duration=2e8, saves=100_001, progress=True, max_steps=100_000_000)
    scene["discretisation"]["elements"] = 2
    out = tmp_path / "long.h5"
    command = [sys.executable, "-m", "dynelastica", "run", str(write(tmp_path, scene)), "-o", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    os.set_blocking(process.stderr.fileno(), False)
    seen, start = b"", time.monotonic()
    while b"ps/s" not in seen and process.poll() is None and time.monotonic() - start < 240:
        seen += process.stderr.read() or b""  # the progress bar: the integration is running
        time.sleep(0.1)
    assert b"ps/s" in seen, seen
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=30)  # it stops between chunks of ~0.5 s
    assert process.returncode == 130, stderr
    assert b"interrupted (Ctrl-C) at t = " in stdout
    with h5py.File(out) as f:
        assert f.attrs["status"] == "interrupted"
        saved = f["time"][:]
        assert len(saved) > 1 and np.all(np.diff(saved) > 0)
        assert np.all(np.isfinite(f["tip/displacement"][:]))
    assert not list(tmp_path.glob("*.partial"))


# 5. tube exponents across (1, 2): solved, or refused naming tube.a
@pytest.mark.parametrize("exponent", [1.0001, 1.9999])
def test_an_exponent_too_close_to_the_ends_is_refused_naming_the_field(exponent, tmp_path, capsys):
    scene = {
        "problem": "cantilever",
        "law": "energetic",
        "tube": {"walls": 20, "b": 14.0, "B": 1.4e6, "Cbar": 450.0, "a": exponent},
        "geometry": {"load_at": 112.0, "length": 150.0},
        "path": {"force": [0.0, 40.0], "points": 4},
        "output": {"figures": False},
    }
    with pytest.raises(d.DynelasticaError, match=r"tube.a = .* is too close to"):
        d.solve_scene(d.parse_scene(scene))
    out = tmp_path / "out.h5"
    assert main(["run", str(write(tmp_path, scene)), "-o", str(out)]) == 2
    assert "tube.a" in capsys.readouterr().err and not out.exists()


def test_an_exponent_near_the_end_that_is_representable_solves():
    scene = {
        "problem": "cantilever",
        "law": "energetic",
        "tube": {"walls": 20, "b": 14.0, "B": 1.4e6, "Cbar": 450.0, "a": 1.001},
        "geometry": {"load_at": 112.0, "length": 150.0},
        "path": {"force": [0.0, 40.0], "points": 4},
        "output": {"harmonic_reference": False},
    }
    result = d.solve_scene(d.parse_scene(scene))
    assert result.status == "complete" and np.all(np.isfinite(np.asarray(result.solution.deflection)))


# 7. output paths are checked before solving, and no .partial is left behind
def test_an_unusable_output_path_fails_before_solving(tmp_path, monkeypatch, capsys):
    def must_not_solve(scene):
        raise AssertionError("solved before the output path was checked")

    monkeypatch.setattr(d, "solve_scene", must_not_solve)
    scene = write(tmp_path, free_vibration())
    folder = tmp_path / "a-folder"
    folder.mkdir()
    assert main(["run", str(scene), "-o", str(folder)]) == 2
    assert "is a folder" in capsys.readouterr().err
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert main(["run", str(scene), "-o", str(blocker / "out.h5")]) == 2
    assert "cannot be written" in capsys.readouterr().err
    assert not list(tmp_path.rglob("*.partial"))


def test_a_failed_write_leaves_no_partial_file(tmp_path, monkeypatch):
    def broken(result, tmp):
        tmp.write_bytes(b"half a file")
        raise OSError("disk full")

    monkeypatch.setattr("dynelastica._io._write", broken)
    with pytest.raises(OSError, match="disk full"):
        d.save(study_result(("20-walled",)), tmp_path / "out.h5")  # hand-built: no solve
    assert list(tmp_path.iterdir()) == []
