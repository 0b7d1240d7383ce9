"""Throughput of a resonance study run four ways (docs/benchmarks.md, "Studies: throughput").

The study: ring-downs of the cantilevered 10-, 20-, 30- and 40-walled tubes (L = 200 nm, 8 elements,
5 mode-1 periods) under the harmonic and the energetic law at the tip amplitudes of docs/resonance.md
§5, A/L = 0.02, 0.05, 0.08, 0.1, 0.12, 0.15, 0.2, one amplitude per lane (56 lanes: the part of that
study that is fixed-step ring-downs). Rows:

- loop: ``solve_scene`` on each lane in turn (a Python loop, as studies were run before);
- vmapped batches: ``solve_study`` in-process, one device;
- 2 host devices: ``solve_study`` in a process started with
  ``XLA_FLAGS=--xla_force_host_platform_device_count=2`` (batches sharded over both);
- Dask: ``solve_study(..., scheduler="local", workers=2)`` (a 2-worker LocalCluster; its start-up is
  included, and reported on its own).

Every row runs in a fresh process with its own empty persistent compilation cache (the default
setting, on a fresh machine) and solves the study twice: the first call pays its compilations as a
first run does (a Dask worker may load what the planner or the other worker compiled first), the
second is the steady rate of a long study (imports excluded from both). Ratios are to the loop's same call; "max |Δω|/ω" compares
each row's frequencies to the loop's.

    .venv/bin/python analysis/bench_study.py [--repeats 1]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

TUBES = ["10-walled", "20-walled", "30-walled", "40-walled"]
LENGTH = 200.0
RELATIVE = [0.02, 0.05, 0.08, 0.1, 0.12, 0.15, 0.2]
LAWS = ["harmonic", "energetic"]

STUDY = {
    "title": "throughput benchmark",
    "mode": "dynamic",
    "problem": "cantilever",
    "law": "energetic",
    "tube": {"preset": "20-walled"},
    "geometry": {"length": LENGTH},
    "discretisation": {"elements": 8},
    "resonance": {"method": "ring-down", "periods": 5.0, "harmonic_reference": False},
    "study": {
        "law": LAWS,
        "tube": {"preset": TUBES},
        "resonance": {"amplitudes": [r * LENGTH for r in RELATIVE]},
    },
}

MODES = ("loop", "vmapped batches", "2 host devices", "Dask, 2 workers")


def run_mode(mode: str) -> dict:
    """One row, in this process: the wall time of two solves and the frequencies, lane by lane."""
    import dynelastica as d

    study = d.parse_study(STUDY)
    out = {"walls": []}
    with contextlib.ExitStack() as stack:
        if mode == "Dask, 2 workers":
            from dask.distributed import Client, LocalCluster

            start = time.perf_counter()
            cluster = stack.enter_context(
                LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0")
            )
            client = stack.enter_context(Client(cluster))
            client.run(lambda: __import__("dynelastica").solve_study and None)  # import JAX
            out["cluster start-up"] = time.perf_counter() - start
        for _ in range(2):
            start = time.perf_counter()
            if mode == "loop":
                results = [d.solve_scene(lane) for lane in study.lanes]
            elif mode == "Dask, 2 workers":
                results = d.solve_study(study, progress=False, scheduler=cluster.scheduler_address).results
            else:
                devices = 2 if mode == "2 host devices" else 1
                results = d.solve_study(study, progress=False, devices=devices).results
            out["walls"].append(time.perf_counter() - start)
    out["omega"] = [float(r.angular_frequency[0]) for r in results]
    return out


def fresh(mode: str) -> dict:
    env = {**os.environ, "DYNELASTICA_CACHE": tempfile.mkdtemp(prefix="bench-study-cache-")}
    if mode == "2 host devices":
        env["XLA_FLAGS"] = "--xla_force_host_platform_device_count=2"
    done = subprocess.run(
        [sys.executable, __file__, "--mode", mode], capture_output=True, text=True, env=env, check=False
    )
    if done.returncode:
        raise RuntimeError(f"{mode}: {done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", choices=MODES, help=argparse.SUPPRESS)
    parser.add_argument("--repeats", type=int, default=1, help="fresh processes per row (median)")
    args = parser.parse_args()
    if args.mode:
        print(json.dumps(run_mode(args.mode)))
        return
    lanes = len(LAWS) * len(TUBES) * len(RELATIVE)
    rows = {}
    for mode in MODES:
        runs = [fresh(mode) for _ in range(args.repeats)]
        rows[mode] = {
            "first": statistics.median(r["walls"][0] for r in runs),
            "second": statistics.median(r["walls"][1] for r in runs),
            "omega": np.asarray(runs[0]["omega"]),
            "start-up": runs[0].get("cluster start-up"),
        }
        print(mode, f"{rows[mode]['first']:.1f} s, then {rows[mode]['second']:.1f} s", flush=True)
    loop = rows["loop"]
    print(
        f"\n{lanes} lanes ({' and '.join(LAWS)} ring-downs, {len(TUBES)} tubes x {len(RELATIVE)} amplitudes, "
        f"L = {LENGTH:g} nm, 8 elements, 5 periods); fresh process and empty compilation cache per row; "
        f"median of {args.repeats}\n"
    )
    print(
        "| row | 1st call, s (compiles) | lanes/min | ratio | 2nd call, s | lanes/min | ratio | "
        "max abs Δω/ω vs loop |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for mode, row in rows.items():
        diff = float(np.nanmax(np.abs(row["omega"] - loop["omega"]) / loop["omega"]))
        cells = []
        for call in ("first", "second"):
            cells.append(f"{row[call]:.1f} | {60 * lanes / row[call]:.0f} | {loop[call] / row[call]:.2f}")
        print(f"| {mode} | {cells[0]} | {cells[1]} | {diff:.1e} |")
    dask = rows["Dask, 2 workers"]
    inproc = rows["vmapped batches"]
    print(
        f"\nDask against in-process vmapped batches: 1st call {dask['first'] / inproc['first']:.2f}x, "
        f"2nd call {dask['second'] / inproc['second']:.2f}x; cluster start-up (2 worker processes and "
        f"their imports, before the 1st call) {dask['start-up']:.1f} s"
    )


if __name__ == "__main__":
    main()
