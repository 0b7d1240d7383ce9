"""The command line end to end: scene in, HDF5 (contract of docs/results.md) and PNGs out."""

import pathlib

import h5py
import numpy as np
import pytest

from dynelastica._cli import main

SCENE = """
problem = "three-point"
law = "frictional"
[tube]
preset = "20-walled"
[geometry]
load_at = 140.0
length = 280.0
[path]
deflection = [0.0, 30.0, 0.0]
points = 10
"""


def test_run_writes_the_results_contract(tmp_path, capsys):
    scene = tmp_path / "tp.toml"
    scene.write_text(SCENE)
    out = tmp_path / "res" / "tp.h5"
    assert main(["run", str(scene), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}" in printed and "tp_force_deflection.png" in printed
    with h5py.File(out) as f:
        assert f.attrs["scene"] == SCENE and f.attrs["status"] == "complete"
        assert "nm" in f.attrs["units"] and f.attrs["version"]
        for name, unit in (("force", "nN"), ("deflection", "nm"), ("rippled_length", "nm")):
            assert f["path"][name].attrs["units"] == unit
            assert f["path"][name].shape == (21,)
            assert f["harmonic/path"][name].shape == (21,)
        np.testing.assert_allclose(
            f["path/deflection"][:], np.r_[np.linspace(0, 30, 11), np.linspace(30, 0, 11)[1:]]
        )
        assert np.all(f["path/force"][1:11] < f["harmonic/path/force"][1:11] + 1e-9)  # rippling softens
        assert f["shape/x"].shape[0] == f["shape/path_index"].shape[0] == 2
        for ds in f["path"].values():
            assert "units" in ds.attrs
    assert (tmp_path / "res" / "tp_shape.png").stat().st_size > 5000


def test_failed_solve_keeps_the_points_before_it(tmp_path, capsys):
    scene = tmp_path / "big.toml"
    # the harmonic slope at ℓ = 112 nm turns vertical at F = 2B/ℓ² ≈ 223 nN
    scene.write_text(
        SCENE.replace('"three-point"', '"cantilever"')
        .replace("140.0", "112.0")
        .replace("length = 280.0", "")
        .replace("deflection = [0.0, 30.0, 0.0]", "force = [0.0, 400.0]")
        .replace('law = "frictional"', 'law = "harmonic"')
    )
    out = tmp_path / "big.h5"
    assert main(["run", str(scene), "-o", str(out), "--no-plot"]) == 1
    err = capsys.readouterr().err
    assert "path point 6 of 11" in err and "vertical" in err
    with h5py.File(out) as f:
        assert f.attrs["status"].startswith("failed")
        assert f["path/force"].shape == (6,) and np.all(np.isfinite(f["path/deflection"][:]))


def test_bad_scene_is_a_clear_error(tmp_path, capsys):
    scene = tmp_path / "bad.toml"
    scene.write_text(SCENE.replace("20-walled", "25-walled"))
    assert main(["run", str(scene)]) == 2
    assert "tube.preset = '25-walled' is unknown" in capsys.readouterr().err


def test_plot_command(tmp_path, capsys):
    scene = tmp_path / "um.toml"
    scene.write_text(
        'problem = "uniform-moment"\nlaw = "energetic"\n[tube]\npreset = "10-walled"\n'
        "[path]\nmoment = [0.0, 1000.0, 0.0]\npoints = 5\n[output]\nfigures = false\n"
    )
    out = tmp_path / "um.h5"
    assert main(["run", str(scene), "-o", str(out)]) == 0
    assert "png" not in capsys.readouterr().out
    assert main(["plot", str(out), "-d", str(tmp_path / "figs")]) == 0
    assert len(list((tmp_path / "figs").glob("um_*.png"))) >= 2


@pytest.mark.slow
def test_default_scene(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run"]) == 0
    printed = capsys.readouterr().out
    assert "wrote out/default.h5" in printed and "default_backbone.png" in printed
    with h5py.File(tmp_path / "out" / "default.h5") as f:  # the main job: energetic vs harmonic backbone
        a, w = f["resonance/amplitude"][()], f["resonance/angular_frequency"][()]
        harmonic = f["resonance/harmonic/angular_frequency"][()]
        a0 = f["resonance"].attrs["rippling_amplitude"]
    below, above = a < a0, a > 1.5 * a0
    assert below.any() and above.any()
    np.testing.assert_allclose(w[below], harmonic[below], rtol=1e-12)  # the same orbits
    assert np.all(w[above] < 0.95 * harmonic[above])  # softened by rippling (measured 0.90 … 0.82)


DYNAMIC = """
mode = "dynamic"
problem = "cantilever"
law = "energetic"
[tube]
preset = "20-walled"
[geometry]
load_at = 112.0
length = 150.0
[discretisation]
elements = 4
[dynamics]
duration = 2000.0
damping = 4e-3
saves = 101
progress = false
[path]
force = [0.0, 30.0]
points = 4
[modal]
modes = 2
"""


def test_dynamic_run_writes_time_series_audit_and_path(tmp_path, capsys):
    scene = tmp_path / "dyn.toml"
    scene.write_text(DYNAMIC)
    out = tmp_path / "dyn.h5"
    assert main(["run", str(scene), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "energy audit" in printed and "dyn_energy.png" in printed
    assert "solver: auto → verlet: the load path spans 3.1 mode-1 periods" in printed
    with h5py.File(out) as f:
        assert f.attrs["status"] == "complete" and f.attrs["solver"] == "verlet"
        assert f.attrs["solver_reason"].startswith("auto → verlet")  # printed too
        n = f["time"].shape[0]
        assert n >= 101 and f["tip/displacement"].shape == (n, 2)
        for name in ("kinetic", "elastic", "external_work", "dissipated", "balance"):
            assert f["energy"][name].attrs["units"] == "aJ" and f["energy"][name].shape == (n,)
        assert f["energy"].attrs["relative_imbalance"] < 1e-6
        assert f["energy/external_work"][-1] > 0 and f["energy/dissipated"][-1] > 0
        assert (
            f["modal/angular_frequency"].shape == (2,)
            and f["modal/angular_frequency"].attrs["units"] == "rad/ps"
        )
        assert f["path/force"].shape == (5,) and f["static/path/force"].shape == (5,)
        np.testing.assert_allclose(f["path/force"][:], [0.0, 7.5, 15.0, 22.5, 30.0])


def test_dynamic_scene_errors(tmp_path, capsys):
    scene = tmp_path / "bad.toml"
    scene.write_text(DYNAMIC.replace("duration = 2000.0", "duration = -1.0"))
    assert main(["run", str(scene)]) == 2
    assert "dynamics.duration must be > 0" in capsys.readouterr().err
    scene.write_text(
        DYNAMIC.replace('law = "energetic"', 'law = "frictional"').replace(
            "[dynamics]", '[dynamics]\nsolver = "dopri5"'
        )
    )
    assert main(["run", str(scene)]) == 2
    assert "dynamics.solver" in capsys.readouterr().err
    scene.write_text(DYNAMIC.replace("length = 150.0", "length = 100.0"))
    assert main(["run", str(scene)]) == 2
    assert "must exceed geometry.load_at" in capsys.readouterr().err


def _python(code_or_args, cache_home, **env):
    """Run a fresh Python (``-c code`` or ``-m dynelastica …``) with the user cache folder at
    ``cache_home`` and no cache setting but ``env``."""
    import os
    import subprocess
    import sys

    environment = {
        k: v for k, v in os.environ.items() if k not in ("DYNELASTICA_CACHE", "JAX_COMPILATION_CACHE_DIR")
    }
    import matplotlib

    # matplotlib's font list stays where it is (in a fresh XDG_CACHE_HOME it is built again, ~3 s)
    environment.setdefault("MPLCONFIGDIR", matplotlib.get_cachedir())
    environment.update(XDG_CACHE_HOME=str(cache_home), **env)
    args = ["-c", code_or_args] if isinstance(code_or_args, str) else list(code_or_args)
    done = subprocess.run(
        [sys.executable, *args], env=environment, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


COMPILE = (
    "import dynelastica as d, jax, jax.numpy as jnp; folder = d.compilation_cache_dir(); "
    "jax.jit(lambda x: jnp.sin(x) * 2)(jnp.ones(3)).block_until_ready(); print(folder)"
)


def test_persistent_compilation_cache_is_on_by_default_and_can_be_turned_off(tmp_path):
    folder = tmp_path / "on" / "dynelastica" / "jax"
    assert _python(COMPILE, tmp_path / "on") == str(folder)  # the user's cache folder
    assert any(folder.iterdir())  # the compiled function was written
    elsewhere = tmp_path / "chosen"
    assert _python(COMPILE, tmp_path / "on", DYNELASTICA_CACHE=str(elsewhere)) == str(elsewhere)
    assert any(elsewhere.iterdir())
    assert _python(COMPILE, tmp_path / "off", DYNELASTICA_CACHE="off") == "None"
    assert not (tmp_path / "off").exists()
    blocked = tmp_path / "a-file"  # a folder under a file cannot be created
    blocked.write_text("")
    assert _python(COMPILE, blocked) == "None"  # the default folder unusable: the cache stays off
    with pytest.raises(AssertionError, match="cannot be created or written"):
        _python(COMPILE, tmp_path / "on", DYNELASTICA_CACHE=str(blocked / "cache"))
    scene = tmp_path / "tp.toml"
    scene.write_text(SCENE.replace("points = 10", "points = 2"))
    run = ["-m", "dynelastica", "run", str(scene), "-o", str(tmp_path / "tp.h5"), "--no-cache"]
    printed = _python(run, tmp_path / "cli")  # the command as users run it (_cli.entry_point)
    assert not (tmp_path / "cli").exists()
    # its output complete, to the last figure, before the process left without its teardown
    pngs = [line.split()[-1] for line in printed.splitlines() if line.endswith(".png")]
    assert len(pngs) == 3 and printed.endswith(pngs[-1])
    assert all(pathlib.Path(p).stat().st_size > 5000 for p in pngs)


def test_the_command_returns_its_exit_code(tmp_path):
    import subprocess
    import sys

    scene = tmp_path / "bad.toml"
    scene.write_text(SCENE.replace("20-walled", "25-walled"))
    done = subprocess.run(
        [sys.executable, "-m", "dynelastica", "run", str(scene)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2 and "tube.preset = '25-walled' is unknown" in done.stderr


def test_material_thresholds_compile_without_host_callbacks():
    """optimistix's bisection checks its bracket with a host callback: compiled as NaN it is cached."""
    import dynelastica as d
    from dynelastica._bending.phase_transforming import _moment_at_driving_force

    law = d.material(d.Tube.from_preset("20-walled"), "energetic").bending
    assert "callback" not in _moment_at_driving_force.lower(law, 0.0).as_text()


def test_shooting_compiles_without_host_callbacks():
    """JAX does not store code with host callbacks in its persistent cache; diffrax's argument checks
    on traced values are such callbacks unless traced as NaN (dynelastica/_jax.py ``compiled``)."""
    import jax.numpy as jnp

    import dynelastica as d
    from dynelastica._resonance import shooting

    system = d.dynamic_beam(d.Tube.from_preset("20-walled"), "energetic", 200.0, 2)
    problem = shooting.shooting_problem(system, None, None)
    text = shooting._solve.lower(problem, problem.guess(5.0), jnp.asarray(5.0)).as_text()
    assert "callback" not in text
