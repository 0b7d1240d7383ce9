"""Start-up and second-run cost of the command line (issue 14, item 1).

Each row is a fresh process, as a user runs it, timed by wall clock: ``dynelastica --help`` (median
of 5), a static scene (runs/cantilever_cycle_energetic.toml, with its figures) and the main job
(``dynelastica run``, the default scene), each run twice on an empty persistent compilation cache
(a temporary folder) and once with the cache off (``--no-cache``). The ratio column is the run
against the first (cold-cache) run of the same scene. With ``--repeat N`` each row is the median of
N runs (each 1st run on a cache folder of its own, empty; each 2nd run on its 1st run's folder).

Usage: python analysis/bench_startup.py [--skip-main-job] [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
STATIC = ROOT / "runs" / "cantilever_cycle_energetic.toml"


def timed(args: list[str], env: dict, cwd: pathlib.Path) -> float:
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "dynelastica", *args], env=env, cwd=cwd, capture_output=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"dynelastica {' '.join(args)} failed:\n{done.stderr.decode()}")
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-main-job", action="store_true")
    parser.add_argument("--repeat", type=int, default=1, help="runs per row (the median is shown)")
    options = parser.parse_args()
    n = options.repeat
    with tempfile.TemporaryDirectory() as folder:
        work = pathlib.Path(folder)
        env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
        env["DYNELASTICA_CACHE"] = str(work / "cache")
        rows = [
            (
                "dynelastica --help (median of 5)",
                statistics.median(timed(["--help"], env, work) for _ in range(5)),
                None,
            )
        ]
        scenes = [("static scene, figures", ["run", str(STATIC), "-o", "static.h5"])]
        if not options.skip_main_job:
            scenes.append(("main job (default scene)", ["run", "-o", "default.h5"]))
        for name, args in scenes:
            colds, warms, offs = [], [], []
            for k in range(n):
                fresh = {**env, "DYNELASTICA_CACHE": str(work / f"cache-{name[:6]}-{k}")}
                colds.append(timed(args, fresh, work))
                warms.append(timed(args, fresh, work))  # the 2nd run on that cache
                offs.append(timed([*args, "--no-cache"], env, work))
                print(f"  measured {name}: {colds[-1]:.2f} / {warms[-1]:.2f} / {offs[-1]:.2f} s", flush=True)
            cold, warm, off = (statistics.median(x) for x in (colds, warms, offs))
            rows += [(f"{name}: 1st run, empty cache", cold, 1.0)]
            rows += [(f"{name}: 2nd run, cache", warm, warm / cold), (f"{name}: cache off", off, off / cold)]
    print(f"{'command line, fresh process each':<48} {'wall s':>7} {'ratio':>6}")
    for name, wall, ratio in rows:
        print(f"{name:<48} {wall:7.2f} {'' if ratio is None else f'{ratio:6.2f}':>6}")


if __name__ == "__main__":
    main()
