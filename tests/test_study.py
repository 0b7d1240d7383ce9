"""Studies (docs/scenes.md, "Studies"): a [study] table expands into lanes; ring-down lanes of one
structure share vmapped batches; in-process, sharded over 2 host devices and on a Dask LocalCluster
the numbers are the same; a stopped study resumes from its file; a failed lane is recorded."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import tomllib

import h5py
import numpy as np
import pytest

import dynelastica as d
from dynelastica._cli import main
from dynelastica.resonance import ring_down_lanes

#: 2 tubes × 2 lengths × 3 amplitudes, one amplitude per lane: ring-down lanes (energetic law,
#: 4 elements, 4 mode-1 periods), below and past rippling (on this mesh the 30-walled tube at 150 nm
#: ripples from a tip amplitude of 5.80 nm: lanes 7 and 8; the others from 10.3 nm or more)
STUDY = """\
title = "study test"
mode = "dynamic"
problem = "cantilever"
law = "energetic"

[tube]
preset = "20-walled"

[geometry]
length = 200.0

[discretisation]
elements = 4

[resonance]
method = "ring-down"
periods = 4.0
harmonic_reference = false

[study]
tube.preset = ["20-walled", "30-walled"]
geometry.length = [150.0, 200.0]
resonance.amplitudes = [2.0, 6.0, 10.0]
"""


def frequencies(run) -> np.ndarray:
    return np.array([r.angular_frequency for r in run.results])


def test_axes_expand_into_validated_lanes():
    study = d.parse_study(STUDY)
    assert len(study) == 12 and study.keys == ("tube.preset", "geometry.length", "resonance.amplitudes")
    assert study.coordinates[5] == {
        "tube.preset": "20-walled",
        "geometry.length": 200.0,
        "resonance.amplitudes": 10.0,
    }
    lane = study.lanes[5]
    assert lane.tube.name == "20-walled" and lane.geometry["length"] == 200.0
    assert lane.dynamic.resonance.amplitudes == (10.0,)  # a number on a list key: a one-element list
    assert "[study]" not in lane.text and lane.title == "study test [" + study.label(5) + "]"
    ranged = d.parse_study(
        STUDY.replace(
            "geometry.length = [150.0, 200.0]", "geometry.length = {start = 100.0, stop = 300.0, num = 3}"
        )
    )
    assert [c["geometry.length"] for c in ranged.coordinates[:9:3]] == [100.0, 200.0, 300.0]
    zipped = d.parse_study(
        STUDY.replace("[study]", '[study]\ncombine = "zip"').replace("[2.0, 6.0, 10.0]", "[2.0, 6.0]")
    )
    assert [tuple(c.values()) for c in zipped.coordinates] == [
        ("20-walled", 150.0, 2.0),
        ("30-walled", 200.0, 6.0),
    ]
    tables = d.parse_study(
        STUDY.replace(
            'tube.preset = ["20-walled", "30-walled"]',
            'tube = [{preset = "10-walled"}, {preset = "40-walled"}]',
        )
    )
    assert {lane.tube.name for lane in tables.lanes} == {"10-walled", "40-walled"}


def test_a_study_from_a_dict_is_the_one_its_file_stores():
    """A dict is written as TOML and read back: the lanes (and their order) are those of the text
    the results file keeps, though TOML groups the dict's dotted keys by table."""
    data = tomllib.loads(STUDY)
    data["study"] = {  # literal dotted keys: the resonance's split by the geometry's
        "resonance.amplitudes": [2.0, 6.0],
        "geometry.length": [150.0, 200.0],
        "resonance.periods": [4.0, 5.0],
    }
    study = d.parse_study(data)
    assert study.keys == ("resonance.amplitudes", "resonance.periods", "geometry.length")
    again = d.parse_study(study.text)
    assert [lane.text for lane in again.lanes] == [lane.text for lane in study.lanes]
    assert again.coordinates == study.coordinates and len(study) == 8
    with pytest.raises(d.SceneError, match=r"study.resonance.amplitudes: a scene value must be a number"):
        d.parse_study({**data, "study": {"resonance": {"amplitudes": [np.array([1.0])]}}})


def test_ranges_give_integers_or_geometric_values():
    study = d.parse_study(
        STUDY.replace(
            "geometry.length = [150.0, 200.0]", "discretisation.elements = {start = 2, stop = 6, num = 3}"
        ).replace(
            "resonance.amplitudes = [2.0, 6.0, 10.0]",
            'resonance.amplitudes = {start = 1.0, stop = 100.0, num = 3, spacing = "log"}',
        )
    )
    assert [lane.dynamic.elements for lane in study.lanes[:9:3]] == [2, 4, 6]
    np.testing.assert_allclose([c["resonance.amplitudes"] for c in study.coordinates[:3]], [1.0, 10.0, 100.0])


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            ("geometry.length = [150.0, 200.0]", "geometry.length = [150.0, -1.0]"),
            "lane 3 .*geometry.length must be > 0",
        ),
        (
            ("geometry.length = [150.0, 200.0]", "colour = [1, 2]"),
            "study.colour: a study axis names a scene key",
        ),
        (
            ("geometry.length = [150.0, 200.0]", "geometry.length = []"),
            "study.geometry.length is an empty list",
        ),
        (("geometry.length = [150.0, 200.0]", "geometry.length = 150.0"), "must be a list of values"),
        (("[study]", '[study]\ncombine = "zip"'), "zip' needs axes of one length"),
        (("geometry.length = [150.0, 200.0]", "geometry.length = {start = 1.0, stop = 2.0}"), "missing num"),
        (
            ("geometry.length = [150.0, 200.0]", "geometry.length = [150.0, 150.0]"),
            "lanes 0 and 3 are the same scene",
        ),
        (("geometry.length = [150.0, 200.0]", '"geometry.length.x" = [1.0]'), "an axis is <table>.<key>"),
        (
            ("geometry.length = [150.0, 200.0]", "geometry = {start = 1.0, stop = 2.0, num = 2}"),
            "a list of tables",
        ),
    ],
)
def test_bad_studies_name_the_field(change, message):
    with pytest.raises(d.SceneError, match=message):
        d.parse_study(STUDY.replace(*change))


def test_a_study_is_not_a_scene():
    with pytest.raises(d.SceneError, match="is a study .*parse_study"):
        d.parse_scene(STUDY)


@pytest.fixture(scope="module")
def stopped_and_resumed(tmp_path_factory):
    """The study stopped after its first 6 lanes (Ctrl-C, from the callback), then resumed."""
    path = tmp_path_factory.mktemp("study") / "study.h5"
    study = d.parse_study(STUDY)
    first = []

    def stop_at_six(lane, status):
        first.append(lane)
        if len(first) == 6:
            raise KeyboardInterrupt

    stopped = d.solve_study(study, path, progress=False, callback=stop_at_six)
    on_file = d.load(path)
    second = []
    resumed = d.solve_study(study, path, progress=False, callback=lambda lane, status: second.append(lane))
    return study, path, first, stopped, on_file, second, resumed


def test_a_stopped_study_keeps_its_lanes_and_resumes(stopped_and_resumed):
    study, path, first, stopped, on_file, second, resumed = stopped_and_resumed
    assert stopped.status == "interrupted" and len(stopped.pending) == 6
    assert "6 of 12 lanes not run" in stopped.message
    assert isinstance(on_file, d.StudyRun) and on_file.status == "interrupted"
    assert [k for k, s in enumerate(on_file.statuses) if s is not None] == sorted(first)
    assert sorted(first + second) == list(range(12))  # the resumed call ran only the pending lanes
    assert resumed.status == "complete" and not resumed.pending
    back = d.load(path)
    assert back.status == "complete"
    np.testing.assert_array_equal(frequencies(back), frequencies(resumed))
    with h5py.File(path) as f:
        assert list(f["study/status"].asstr()[()]) == ["complete"] * 12
        assert list(f["study/tube.preset"].asstr()[()]) == [c["tube.preset"] for c in study.coordinates]
        assert f["study/geometry.length"].attrs["units"] == "nm"
    # the study figure: one B_eff/B curve per (tube, length), its 3 amplitude lanes as its points
    figure = d.figures(path)["study"]
    curves = [line for line in figure.axes[0].lines if line.get_label().startswith("preset=")]
    assert len(curves) == 4 and all(len(line.get_xdata()) == 3 for line in curves)
    # the lanes: every frequency found; below rippling B_eff/B = 1 up to the geometric stiffening
    # (measured at most 1.0001), past it softer, the more the deeper (measured 0.998 at 6 nm, 0.77 at 10)
    ratio = np.array([r.stiffness_ratio[0] for r in resumed.results])
    smooth = np.delete(ratio, [7, 8])
    assert np.all(np.isfinite(ratio)) and np.all(np.abs(smooth - 1) < 5e-4)
    assert ratio[8] < 0.9 < ratio[7] < ratio[6]


def test_an_edited_study_keeps_its_lanes(stopped_and_resumed, tmp_path):
    """The amplitude 10 nm dropped from the study: its 8 remaining lanes, re-indexed, are all found
    in the file, so resuming runs nothing, and each keeps its own numbers and coordinates."""
    study, path, *_, resumed = stopped_and_resumed
    edited = d.parse_study(STUDY.replace("[2.0, 6.0, 10.0]", "[2.0, 6.0]"))
    copy = tmp_path / "edited.h5"
    copy.write_bytes(path.read_bytes())
    ran = []
    run = d.solve_study(edited, copy, progress=False, callback=lambda lane, status: ran.append(lane))
    assert ran == [] and run.status == "complete" and len(run) == 8
    back = d.load(copy)
    old = {lane.text: r for lane, r in zip(study.lanes, resumed.results, strict=True)}
    for lane, result in zip(edited.lanes, back.results, strict=True):
        np.testing.assert_array_equal(result.angular_frequency, old[lane.text].angular_frequency)
    assert list(back.coordinate("resonance.amplitudes")) == [2.0, 6.0] * 4


def test_lanes_of_a_batch_keep_their_own_amplitudes_and_cycles():
    """Rows of unequal lanes sliced back to their lanes: a batch of a damped tube with one amplitude
    and one with two (and other analysed cycles) equals each run alone, bitwise (all padded to 3
    rows: one compilation, the structure of STUDY's batches, below rippling at 200 nm)."""
    tubes = [d.Tube.from_preset(t) for t in ("20-walled", "30-walled")]
    systems = [d.dynamic_beam(t, "energetic", 200.0, 4, damping=1e-3) for t in tubes]
    amplitudes, cycles = [[2.0], [2.0, 6.0]], [1, 2]
    batch = ring_down_lanes(systems, amplitudes, periods=4.0, cycles=cycles, rows=3)
    for system, a, c, curve in zip(systems, amplitudes, cycles, batch, strict=True):
        alone = ring_down_lanes([system], [a], periods=4.0, cycles=c, rows=3)[0]
        assert curve.amplitude.shape == (len(a),)
        for field in ("amplitude", "angular_frequency", "damping_ratio"):
            np.testing.assert_array_equal(getattr(curve, field), getattr(alone, field))
    # viscous damping c = 1e-3/ps (mass-proportional): ζ₁ = c/(2ω₁) = 0.062119 (measured 0.062118 and
    # 0.062109: within 1.7e-4)
    zeta = 1e-3 / (2 * batch[1].linear_angular_frequency)
    np.testing.assert_allclose(batch[1].damping_ratio, zeta, rtol=1e-3)


ENGINES = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    import dynelastica as d

    if __name__ == "__main__":
        study = d.parse_study(sys.stdin.read())
        out = {}
        for name, options in (("sharded", dict(devices=2)), ("dask", dict(scheduler="local", workers=2))):
            run = d.solve_study(study, progress=False, **options)
            out[name] = [[float(w).hex() for w in r.angular_frequency] for r in run.results]
            out[name + " status"] = run.status.value
        print(json.dumps(out))
    """
)


def test_sharded_and_dask_runs_match_the_in_process_one(stopped_and_resumed, tmp_path):
    """In a fresh process with 2 host CPU devices: the batches sharded over both, then the lanes on a
    2-worker Dask LocalCluster (whose workers inherit the 2 devices): bitwise equal to each other
    (the rows of a vmapped batch do not depend on how the batch is split), and equal to the
    in-process run on one device to round-off. Measured: bitwise on the host of 2026-12-22; on this
    AMD EPYC host (2026-12-24) 11 of the 12 lanes differ by at most 3.9e-15 relative, the rippled
    ones too (not taken apart: the per-device batch size, or the code of a process of 2 devices)."""
    resumed = stopped_and_resumed[-1]
    script = tmp_path / "engines.py"
    script.write_text(ENGINES)
    # one compilation cache for the process and its Dask workers (which inherit the 2 devices and
    # split their batches the same way): the workers load what the sharded run compiled
    cache = tmp_path / "cache"
    env = {
        **os.environ,
        # the suite's own XLA flags kept (tests/conftest.py)
        "XLA_FLAGS": os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2",
        "DYNELASTICA_CACHE": str(cache),
    }
    done = subprocess.run(
        [sys.executable, str(script)], input=STUDY, capture_output=True, text=True, env=env, timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["sharded status"] == "complete" and out["dask status"] == "complete"
    assert out["dask"] == out["sharded"]
    sharded = np.array([[float.fromhex(w) for w in r] for r in out["sharded"]])
    np.testing.assert_allclose(sharded, frequencies(resumed), rtol=1e-12, atol=0)


def test_a_failed_lane_is_recorded_and_the_others_run(tmp_path, capsys):
    """Two lanes side by side: a ring-down that completes, and shooting with damping, which the
    resonance runner refuses when the lane runs; the study goes on, the file and the exit code say so."""
    scene = STUDY.replace(
        """tube.preset = ["20-walled", "30-walled"]
geometry.length = [150.0, 200.0]
resonance.amplitudes = [2.0, 6.0, 10.0]""",
        """combine = "zip"
resonance.method = ["ring-down", "shooting"]
dynamics.damping = [0.0, 1.0e-3]""",
    ).replace("harmonic_reference = false", "harmonic_reference = false\namplitudes = [2.0, 6.0, 10.0]")
    path = tmp_path / "failing.toml"
    path.write_text(scene)
    out = tmp_path / "failing.h5"
    assert main(["run", str(path), "-o", str(out)]) == 1
    printed = capsys.readouterr()
    assert "lane 1 (resonance.method='shooting', dynamics.damping=0.001): failed" in printed.err
    run = d.load(out)
    assert run.statuses == (d.Status.COMPLETE, d.Status.FAILED) and run.status == "failed"
    assert run.results[1] is None and "needs a conservative law" in run.messages[1]
    assert np.all(np.isfinite(run.results[0].angular_frequency))
