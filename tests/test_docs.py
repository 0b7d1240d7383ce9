"""The documentation runs: every ```python block of README.md and docs/*.md, and every complete scene
(a ```toml block with a top-level ``problem`` key; a study scene is parsed as a study).

The blocks of one file run in order in one namespace (like a notebook), in a temporary working
directory, so each file is one test.

Runtime, measured on the 2-core machine, compilation included: docs/api.md 54 s (each block states
its own time), docs/results.md 10 s, README.md 9 s, docs/kinetics.md 1 s; files without python
blocks are skipped. With ``-n auto`` they run beside the rest of the suite. The TOML scenes are only
parsed (1 s in all).
"""

from __future__ import annotations

import pathlib
import re
import shutil
import tomllib

import pytest

import dynelastica as d
import kinetics
from dynelastica._scene.parse import is_lane_study

ROOT = pathlib.Path(__file__).resolve().parents[1]
FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)\s*$")


def blocks(file: pathlib.Path, language: str) -> list[tuple[int, str]]:
    """(first line number, code) of each fenced block of ``language`` in ``file``."""
    found, current, start, inside = [], [], 0, None
    for number, line in enumerate(file.read_text(encoding="utf-8").splitlines(), start=1):
        match = FENCE.match(line)
        if inside is None and match:
            inside, current, start = match.group(1), [], number + 1
        elif inside is not None and line.strip() == "```":
            if inside == language:
                found.append((start, "\n".join(current) + "\n"))
            inside = None
        elif inside is not None:
            current.append(line)
    return found


def is_scene(text: str) -> bool:
    """Whether a TOML block is a complete scene: a ``problem`` key before its first table."""
    for line in text.splitlines():
        if line.lstrip().startswith("["):
            return False
        if re.match(r"^problem\s*=", line):
            return True
    return False


# the slow test of this file: docs/api.md alone runs 54 s (see the module docstring)
@pytest.mark.parametrize("file", FILES, ids=lambda f: f.name)
def test_python_blocks_run(file, tmp_path, monkeypatch):
    code = blocks(file, "python")
    if not code:
        pytest.skip(f"{file.name} has no python blocks")
    shutil.copytree(ROOT / "runs", tmp_path / "runs")  # README's scenes are named from the repository root
    monkeypatch.chdir(tmp_path)
    registered = dict(kinetics.REGISTRY)  # an example law defined in the docs must not stay registered
    namespace = {"__name__": f"docs_{file.stem}"}
    try:
        for start, text in code:
            # padded so that a traceback gives the line number in the Markdown file; dont_inherit:
            # this module's `from __future__ import annotations` must not reach the docs' code
            code_object = compile("\n" * (start - 1) + text, str(file), "exec", dont_inherit=True)
            exec(code_object, namespace)
    finally:
        kinetics.REGISTRY.clear()
        kinetics.REGISTRY.update(registered)


@pytest.mark.parametrize("file", FILES, ids=lambda f: f.name)
def test_toml_scenes_parse(file):
    scenes = [(start, text) for start, text in blocks(file, "toml") if is_scene(text)]
    if not scenes:
        pytest.skip(f"{file.name} has no complete scene")
    for start, text in scenes:
        source = f"{file.name}:{start}"
        if is_lane_study(tomllib.loads(text)):  # a study scene (docs/scenes.md, "Studies")
            d.parse_study(text, source=source)
        else:
            d.parse_scene(text, source=source)
