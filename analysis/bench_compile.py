"""First-run cost of a dynamic run: tracing and compilation against execution (issues 11 and 14).

Each row is a fresh process with the persistent compilation cache off: a 3-element cantilever (20-walled,
L = 150 nm, mode 1 at 2 nm) under a law and a stepper, run once (tracing, lowering and XLA compilation
included) and then again in the same process (execution only: the compiled structure is reused). The
phases of the first run are JAX's own monitoring events. The last two dynamic rows have a sharp phase
boundary (``boundaries="sharp"``, the implicit step). The last row times ``initial_state`` of a
frictional beam (its rippled fractions from the start state), first and second call.

Usage: python analysis/bench_compile.py [--boundaries cells|sharp] [--repeats N]
(``PYTHONPATH=<another checkout> python analysis/bench_compile.py`` times that version of the library;
``--against <another checkout>`` times both, alternated row by row, ``--repeats`` times each.)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CASE = """
import collections, json, sys, time
import jax.monitoring
events = collections.defaultdict(float)
jax.monitoring.register_event_duration_secs_listener(lambda e, d, **k: events.__setitem__(e, events[e] + d))
import numpy as np
import dynelastica as d

law, solver, boundaries = sys.argv[1], sys.argv[2], sys.argv[3]
tube = d.Tube.from_preset("20-walled")
system = d.dynamic_beam(tube, law, 150.0, 3, boundaries=boundaries)
q0 = d.mode_state(system.beam, 1, 2.0)
if solver == "initial_state":
    started = time.perf_counter(); d.initial_state(system, q0); first = time.perf_counter() - started
    started = time.perf_counter(); d.initial_state(system, q0); second = time.perf_counter() - started
    print(json.dumps(dict(first=first, second=second))); sys.exit()
cells = system.kinetics is not None and boundaries == "cells"
phase = system.beam.rippled_fraction(system.beam.rest()) if cells else None
y0 = d.initial_state(system, q0, phase=phase)
dt = d.stable_step(system, 0.9)
stepper, step = (d.VelocityVerlet(), dt) if solver == "verlet" else (d.ImplicitMidpoint(), 10 * dt)
def run():
    return d.simulate(system, y0, 200 * dt, save_times=np.linspace(0, 200 * dt, 41), solver=stepper, dt=step,
                      progress=False)
events.clear(); started = time.perf_counter(); run(); first = time.perf_counter() - started
phases = {k.rsplit("/", 1)[-1]: v for k, v in events.items()}
started = time.perf_counter(); run(); second = time.perf_counter() - started
print(json.dumps(dict(first=first, second=second, **phases)))
"""


def measure(law: str, solver: str, boundaries: str = "cells", path: str | None = None) -> dict:
    env = {**os.environ, "DYNELASTICA_CACHE": "off"}
    if path is not None:  # that checkout's library first on the path
        env["PYTHONPATH"] = os.pathsep.join([path, *filter(None, [os.environ.get("PYTHONPATH")])])
    command = [sys.executable, "-c", CASE, law, solver, boundaries]
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{law} {solver} failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


ROWS = [
    ("energetic", "verlet", "cells"),
    ("frictional", "verlet", "cells"),
    ("energetic", "implicit", "cells"),
    ("frictional", "implicit", "cells"),
    ("energetic", "implicit", "sharp"),
    ("frictional", "implicit", "sharp"),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--boundaries", choices=["cells", "sharp"], help="only the rows of this representation"
    )
    parser.add_argument("--against", help="another checkout, timed alternately with this one")
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    versions = {"this": None} if args.against is None else {"this": None, "other": args.against}
    print(
        f"{'law':<11} {'stepper':<14} {'boundaries':<10} {'version':<7} {'1st run s':>9} {'trace s':>8} {'lower s':>8} {'XLA s':>7} {'2nd run s':>9}"
    )
    for law, solver, boundaries in ROWS:
        if args.boundaries not in (None, boundaries):
            continue
        for _ in range(args.repeats):
            for version, path in versions.items():
                m = measure(law, solver, boundaries, path)
                trace = m.get("jaxpr_trace_duration", 0.0)
                lower = m.get("jaxpr_to_mlir_module_duration", 0.0)
                xla = m.get("backend_compile_duration", 0.0)
                print(
                    f"{law:<11} {solver:<14} {boundaries:<10} {version:<7} {m['first']:9.2f} {trace:8.2f} {lower:8.2f} {xla:7.2f} {m['second']:9.3f}",
                    flush=True,
                )
    if args.boundaries in (None, "cells") and args.against is None:
        m = measure("frictional", "initial_state")
        print(
            f"{'frictional':<11} {'initial_state':<14} {'cells':<10} {'this':<7} {m['first']:9.2f} {'':>8} {'':>8} {'':>7} {m['second']:9.3f}"
        )


if __name__ == "__main__":
    main()
