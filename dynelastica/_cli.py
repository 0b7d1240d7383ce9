"""Command line: ``dynelastica run [SCENE.toml] [-o OUT.h5]`` and ``dynelastica plot OUT.h5``.

Everything here is a few lines over the public Python API (``load_scene``, ``solve_scene``, ``save``,
``save_figures``, ``summary``). Arguments are parsed before JAX is imported, so ``--help`` and
``--version`` answer at once.
"""

from __future__ import annotations

import argparse
import importlib.resources
import os
import pathlib
import sys
import time

from ._settings import CACHE_ENV
from ._status import EXIT_CODES, USAGE_EXIT_CODE, Status
from ._version import __version__

DEFAULT_SCENE = "default.toml"

DESCRIPTION = """\
Mechanics of thick multiwalled carbon nanotubes with rippling: solve a scene file (static paths,
dynamic runs, resonance) and write an HDF5 results file and PNG figures.

Exit codes: 0 complete; 1 the run ended incomplete, failed, diverged or inaccurate (the file is
written, its status says why); 130 interrupted; 2 malformed scene or unusable output path (nothing
written)."""


def _default_scene_text() -> str:
    return importlib.resources.files("dynelastica").joinpath("_data", DEFAULT_SCENE).read_text()


def _run(args) -> int:
    if args.no_plot:
        return _solve(args, None)
    from ._plot.worker import FigureWorker  # started before JAX is imported: docs/api.md §6

    with FigureWorker() as worker:
        return _solve(args, worker)


def _solve(args, worker) -> int:
    if args.no_cache:
        if "dynelastica._jax" in sys.modules:  # called in a process that already runs JAX
            from ._jax import set_compilation_cache

            set_compilation_cache(None)
        else:  # read when JAX starts, before its first compilation
            os.environ[CACHE_ENV] = "off"
    from . import parse_scene, save, solve_scene
    from ._io import check_output_path
    from ._report import summary
    from ._scene.study import Study, load_scene_or_study

    if args.scene is None:
        scene = parse_scene(_default_scene_text(), source=f"default scene ({DEFAULT_SCENE})")
        stem = "default"
    else:
        scene = load_scene_or_study(args.scene)
        stem = pathlib.Path(args.scene).stem
    out = check_output_path(args.output if args.output else pathlib.Path("out") / f"{stem}.h5")
    start = time.perf_counter()
    if isinstance(scene, Study):  # written after every unit, resumed from ``out``
        from . import solve_study

        result = solve_study(
            scene,
            out,
            devices=args.devices,
            scheduler=args.scheduler,
            workers=args.workers,
            resume=not args.restart,
        )
        elapsed, figures = time.perf_counter() - start, scene.lanes[0].figures
    else:
        result = solve_scene(scene)
        elapsed, figures = time.perf_counter() - start, scene.figures
        save(result, out)
    for line in summary(result):
        print(line)
    print(f"solved in {elapsed:.2f} s (including compilation)")
    print(f"wrote {out}")
    if figures and worker is not None:
        for png in worker.draw(out):
            print(f"wrote {png}")
    if result.status != "complete":
        print(f"error: {result.status.value}: {result.message} (what was computed is saved)", file=sys.stderr)
    return result.status.exit_code


def _plot(args) -> int:
    from ._plot import save_figures

    for png in save_figures(args.results, args.output_dir):
        print(f"wrote {png}")
    return 0


def parser() -> argparse.ArgumentParser:
    main_parser = argparse.ArgumentParser(
        prog="dynelastica", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    main_parser.add_argument("--version", action="version", version=f"dynelastica {__version__}")
    sub = main_parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="solve a scene file and write HDF5 (and figures)")
    run.add_argument("scene", nargs="?", help="scene TOML file (default: the built-in default scene)")
    run.add_argument("-o", "--output", help="results file (default: out/<scene>.h5)")
    run.add_argument("--no-plot", action="store_true", help="do not write figures")
    run.add_argument(
        "--no-cache",
        action="store_true",
        help=f"do not use the persistent compilation cache (also: {CACHE_ENV}=off)",
    )
    study = run.add_argument_group("studies (a scene whose [study] table has axes)")
    study.add_argument(
        "--devices", type=int, help="local JAX devices to split the vmapped batches over (default: all)"
    )
    study.add_argument(
        "--scheduler",
        help="run the lanes on Dask: 'local' (a LocalCluster) or a scheduler address (default: in-process)",
    )
    study.add_argument(
        "--workers", type=int, help="workers of --scheduler local (default: [study] workers, 2)"
    )
    study.add_argument(
        "--restart", action="store_true", help="run every lane again (default: resume from the results file)"
    )
    plot = sub.add_parser("plot", help="write the figures of a results file as PNG")
    plot.add_argument("results", help="results HDF5 file")
    plot.add_argument("-d", "--output-dir", help="folder for the PNGs (default: beside the file)")
    return main_parser


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from ._errors import DynelasticaError

    try:
        return _run(args) if args.command == "run" else _plot(args)
    except DynelasticaError as error:
        print(f"error: {error}", file=sys.stderr)
        return USAGE_EXIT_CODE
    except OSError as error:
        print(f"error: {error}", file=sys.stderr)
        return USAGE_EXIT_CODE
    except KeyboardInterrupt:  # outside a dynamic run (which stops itself and writes its file)
        print("error: interrupted; nothing was written", file=sys.stderr)
        return EXIT_CODES[Status.INTERRUPTED]


def entry_point() -> None:
    """The ``dynelastica`` command and ``python -m dynelastica``: :func:`main`, then the exit handlers a
    normal exit runs (logging, JAX's, weakref finalisers, multiprocessing's children), and the process
    ends without tearing the interpreter down. That teardown (freeing JAX's modules and its XLA
    client) took 0.3–0.4 s of every command (measured: the static scene's second run, 3.2 → 2.7 s
    wall; a bare ``import jax`` script, 2.11 → 1.68 s); nothing it does is needed once every file is
    closed. In a Python session, call :func:`main` instead."""
    import atexit

    code = main()
    atexit._run_exitfuncs()  # the handlers of a normal exit (private, but in CPython since 3.0)
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed pipe: leave it to a normal exit, which reports it
        sys.exit(code)
    os._exit(code)


if __name__ == "__main__":
    entry_point()
