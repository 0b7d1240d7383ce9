"""Scene files: every runs/ scene parses; bad scenes raise errors that name the field."""

import pathlib

import pytest

import dynelastica as d
from dynelastica._scene.study import load_scene_or_study

RUNS = pathlib.Path(__file__).parent.parent / "runs"

BASE = """
problem = "cantilever"
law = "frictional"
[tube]
preset = "20-walled"
[geometry]
load_at = 112.0
[path]
force = [0.0, 40.0, 0.0]
points = 10
"""


@pytest.mark.parametrize("scene", sorted(RUNS.glob("*.toml")), ids=lambda p: p.stem)
def test_runs_scenes_parse(scene):
    s = load_scene_or_study(scene)  # as `dynelastica run` reads it: a study scene as a study
    for lane in s.lanes if isinstance(s, d.Study) else [s]:
        assert lane.problem in (
            "uniform-moment",
            "cantilever",
            "three-point",
            "tip-load",
            "forest",
            "size-effect",
        )


def test_base_scene():
    s = d.parse_scene(BASE)
    assert s.tube.name == "20-walled" and len(s.path) == 21 and s.path.control == "force"
    assert s.path.values[10] == 40.0


def test_explicit_tube():
    s = d.parse_scene(
        BASE.replace('preset = "20-walled"', "walls = 20\nb = 14.0\nYs = 230.0\nCbar = 450.0\na = 1.42")
    )
    assert float(s.tube.surface_modulus) == pytest.approx(230.0)


@pytest.mark.parametrize(
    "old, new, message",
    [
        ('preset = "20-walled"', 'preset = "50-walled"', "tube.preset.*50-walled"),
        ('preset = "20-walled"', "walls = 20\nb = 14.0\nB = 1.4e6\nCbar = 450.0\na = 2.5", "tube.a"),
        ('preset = "20-walled"', "walls = 20\nb = 14.0\nB = 1.4e6\nCbar = 450.0", "missing: a"),
        ("[path]\nforce = [0.0, 40.0, 0.0]\npoints = 10", "", r"\[path\] is missing"),
        ("load_at = 112.0", "load_at = -112.0", "geometry.load_at must be > 0"),
        ("load_at = 112.0", "load_at = 112.0\nlength = -5.0", "geometry.length must be > 0"),
        ("load_at = 112.0", "load_at = 112.0\nlength = 50.0", "geometry.length"),
        ('problem = "cantilever"', 'problem = "torsion"', "problem = 'torsion'.*uniform-moment"),
        ('law = "frictional"', 'law = "plastic"', "law = 'plastic'.*harmonic"),
        ('law = "frictional"', "", "law = None"),
        ("points = 10", "points = 0", "path.points"),
        ("points = 10", "points = 10\ndeflection = [1.0, 2.0]", "exactly one of force, deflection"),
        ("points = 10", "points = 10\nmoment = [1.0, 2.0]", r"unknown key\(s\) moment"),
        ("force = [0.0, 40.0, 0.0]", "force = [0.0]", "at least two vertices"),
        ("load_at = 112.0", "load_at = 112.0\nspan = 3.0", r"\[geometry\]: unknown key\(s\) span"),
        ('law = "frictional"', 'law = "frictional"\nmode = "quantum"', "mode = 'quantum'"),
        (
            'law = "frictional"',
            'law = "frictional"\nmode = "dynamic"\n[dynamics]\nduration = 1.0\nsolver = "tsit5"',
            "cannot evolve the phase state",
        ),
        ('law = "frictional"', 'law = "viscous"', "needs \\[kinetics\\] parameters"),
        (
            'law = "frictional"',
            'law = "viscous"\n[kinetics]\neta = 1.0\nthresholds = "some"',
            "kinetics.thresholds",
        ),
        ("[path]", "[dynamics]\nduration = 1.0\n[path]", r"\[dynamics\] is only used with mode"),
        ("[path]", "[path]\nforce = [1.0, 2.0]\n[oops]", "unknown key"),
    ],
)
def test_bad_scenes_name_the_field(old, new, message):
    assert old in BASE
    with pytest.raises(d.SceneError, match=message):
        d.parse_scene(BASE.replace(old, new, 1))


def test_malformed_toml():
    with pytest.raises(d.SceneError, match="not valid TOML"):
        d.parse_scene("problem = \n[tube")


def test_missing_file(tmp_path):
    with pytest.raises(d.SceneError, match="cannot read scene file"):
        d.load_scene(tmp_path / "nope.toml")


def test_size_effect_scene_rejects_tube_table():
    with pytest.raises(d.SceneError, match=r"remove \[tube\]"):
        d.parse_scene('problem = "size-effect"\nlaw = "energetic"\n[tube]\npreset = "20-walled"')
    with pytest.raises(d.SceneError, match="study.tubes"):
        d.parse_scene('problem = "size-effect"\nlaw = "energetic"\n[study]\ntubes = ["7-walled"]')


def test_non_utf8_scene_file_is_a_scene_error(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(BASE.encode() + b'title = "\xe9"\n')
    with pytest.raises(d.SceneError, match="not UTF-8"):
        d.load_scene(path)


def test_scene_as_a_dict_is_the_same_scene():
    import tomllib

    from_text, from_dict = d.parse_scene(BASE), d.parse_scene(tomllib.loads(BASE))
    assert from_dict.problem == from_text.problem and from_dict.geometry == from_text.geometry
    assert float(from_dict.path.values[10]) == float(from_text.path.values[10]) == 40.0
    assert tomllib.loads(from_dict.text) == tomllib.loads(BASE)


def test_wrong_argument_types_raise_dynelastica_errors():
    with pytest.raises(d.DynelasticaError, match="Scene"):
        d.solve_scene(None)
    with pytest.raises(d.DynelasticaError, match="TOML text"):
        d.parse_scene(b"\xff")
    with pytest.raises(d.DynelasticaError, match="tube must be a Tube"):
        d.dynamic_beam("20-walled", "energetic", 200.0, 4)
