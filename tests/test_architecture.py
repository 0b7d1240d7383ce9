"""The package's shape (docs/architecture.md): every module imports alone, imports go only downwards
through the layers and form no cycle, problems are looked up in a registry, modules stay small."""

from __future__ import annotations

import ast
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
PACKAGES = ("dynelastica", "kinetics")

#: module prefix → layer, bottom up (docs/architecture.md); a module may import its own layer or below
LAYERS = {
    "dynelastica._version": 0,
    "dynelastica._errors": 0,
    "dynelastica._status": 0,
    "dynelastica._jax": 0,
    "dynelastica._exported": 0,
    "dynelastica._settings": 0,
    "dynelastica._custom_types": 0,
    "dynelastica._numerics": 0,
    "dynelastica._tube": 1,
    "dynelastica._bending": 1,
    "kinetics": 1,
    "dynelastica._material": 1,
    "dynelastica._beam": 2,
    "dynelastica._loads": 3,
    "dynelastica._static": 4,
    "dynelastica._dynamics": 4,
    "dynelastica._resonance": 5,
    "dynelastica._scene.schema": 6,
    "dynelastica._scene.toml": 6,
    "dynelastica._results": 7,
    "dynelastica._scene": 8,
    "dynelastica._io": 9,
    "dynelastica._save": 9,
    "dynelastica._hdf5": 9,
    "dynelastica._report": 9,
    "dynelastica._load": 9,
    "dynelastica._plot": 10,
    "dynelastica._study": 10,
    "dynelastica._cli": 11,
    "dynelastica.__main__": 11,
    "dynelastica.resonance": 11,
    "dynelastica": 11,  # the package's lazy public surface
}


def _modules() -> dict[str, pathlib.Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


MODULES = _modules()


def _layer(module: str) -> int:
    best = max((p for p in LAYERS if module == p or module.startswith(p + ".")), key=len)
    return LAYERS[best]


def _imports(module: str, path: pathlib.Path) -> set[str]:
    """Project modules ``module`` imports at run time (not under ``if TYPE_CHECKING``)."""
    tree = ast.parse(path.read_text())
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()

    def visit(node, typing_only=False):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                candidate = f"{base}.{alias.name}"
                found.add(candidate if candidate in MODULES else base)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return {m for m in found if m in MODULES and m != module}


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def test_imports_go_down_the_layers():
    upward = [
        f"{m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})"
        for m, targets in GRAPH.items()
        for t in targets
        if _layer(t) > _layer(m)
    ]
    assert not upward, "\n".join(upward)


def test_import_graph_is_acyclic():
    state: dict[str, int] = {}

    def walk(node, stack):
        state[node] = 1
        for nxt in sorted(GRAPH[node]):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt) :] + [nxt]
                pytest.fail("import cycle: " + " → ".join(cycle))
            if nxt not in state:
                walk(nxt, stack + [nxt])
        state[node] = 2

    for module in sorted(GRAPH):
        if module not in state:
            walk(module, [module])


#: run in a fresh interpreter: import the third-party stack (no JAX computation: its backend is not
#: started), then fork one child per project module, which imports that module alone
_FORKER = """
import importlib, json, multiprocessing, sys, traceback
import jax, diffrax, equinox, optimistix, h5py, numpy

def one(name):
    try:
        importlib.import_module(name)
    except Exception:
        return traceback.format_exc(limit=3)
    return None

if __name__ == "__main__":
    names = json.loads(sys.argv[1])
    with multiprocessing.get_context("fork").Pool(2, maxtasksperchild=1) as pool:
        print(json.dumps(dict(zip(names, pool.map(one, names)))))
"""


def test_every_module_imports_alone_in_a_fresh_process():
    # One fresh process per module, forked from a fresh interpreter that has imported only the
    # third-party stack (jax, diffrax, …): each child imports its module with no project module
    # loaded, as a new interpreter would, without paying the ~3 s JAX import 90 times.
    import json
    import subprocess
    import sys

    names = sorted(MODULES)
    run = subprocess.run(
        [sys.executable, "-c", _FORKER, json.dumps(names)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    failures = {m: r for m, r in json.loads(run.stdout.strip().splitlines()[-1]).items() if r}
    assert not failures, "\n\n".join(f"{m}:\n{r}" for m, r in failures.items())


def test_no_problem_dispatch_by_string_outside_the_registry():
    pattern = re.compile(r"problem\s*(==|!=|in)\s*[\"'(]")
    hits = [
        f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
        for m, p in MODULES.items()
        if m != "dynelastica._scene.registry"
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert not hits, "\n".join(hits)


def test_modules_stay_small():
    big = [
        f"{p.relative_to(ROOT)} ({n} lines)"
        for p in MODULES.values()
        if (n := len(p.read_text().splitlines())) > 400
    ]
    assert not big, "modules over 400 lines: " + ", ".join(big)


def _function_lengths(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            docstring = (
                body[0].end_lineno - body[0].lineno + 1
                if isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                else 0
            )
            yield node, node.end_lineno - node.lineno + 1, docstring


def test_functions_stay_short():
    """No function over 60 lines, except where a ``# long:`` comment just above it says why; even
    then its code, without the docstring, stays within 60 lines."""
    long = []
    for name, path in MODULES.items():
        lines = path.read_text().splitlines()
        for node, length, docstring in _function_lengths(ast.parse("\n".join(lines))):
            first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            why = first >= 2 and lines[first - 2].lstrip().startswith("# long:")
            if length > 60 and not why or length - docstring > 60:
                long.append(f"{name}.{node.name} ({length} lines, docstring {docstring})")
    assert not long, "functions over 60 lines: " + ", ".join(long)
