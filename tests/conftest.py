import atexit
import os
import shutil
import tempfile

# The suite pays compilation as a fresh machine does (CI): its persistent compilation cache starts
# empty in every run, in a folder of its own that the xdist workers and the subprocesses the tests
# start share (a structure one worker compiled, the other loads instead of compiling it again), and
# that is removed at the end. Measured on the full suite (2 workers): 16 min 33 s of CPU time with
# it, 18 min 52 s without. A developer's own DYNELASTICA_CACHE (a folder, or off) is kept. Read when
# dynelastica starts JAX.
if "DYNELASTICA_CACHE" not in os.environ:
    os.environ["DYNELASTICA_CACHE"] = tempfile.mkdtemp(prefix="dynelastica-suite-cache-")
    atexit.register(shutil.rmtree, os.environ["DYNELASTICA_CACHE"], ignore_errors=True)

# The suite compiles without XLA's while-loop-invariant code motion, the HLO pass that took the most
# of its compilation time (perf, test_mattiasson_table_and_independent_references: 31 % of the
# test's samples in the HLO simplification pipeline, 9.5 % in this pass alone, the largest of
# them). It only moves loop-invariant computations out of loop bodies, so the numbers are the same
# (the main job printed the same table with and without it; test_study's sharded run, compiled
# with it, was bitwise equal to the in-process one, compiled without; so was test_reliability's
# 800 nm Verlet vibration, run with and without it, to its last bit). LLVM at -O0
# (--xla_backend_optimization_level=0) is not used: it changed that vibration's audits (their
# ratio 4.85 → 6.55, the test failed) and saved nothing (9 min 10 s against 9 min 21 s, 2026-12-24,
# one run each). Measured alternately on the 2-core machine, 2026-12-24: test_tip_load,
# test_implicit and test_resonance on 2 workers took 190 and 182 s without the pass, 219 and
# 202 s with it (0.88×); test_mattiasson_table_and_independent_references compiled in 8.0 s
# against 19.0 s. (Two full runs made one after the other on 2026-12-23, 12 min 28 s with the
# pass and 8 min 54 s without, also carried the machine's drift: the same suite without it took
# 9 min 21 s and 11 min 23 s an hour apart.) Appended to the developer's own XLA_FLAGS; the
# subprocesses the tests start inherit it.
os.environ["XLA_FLAGS"] = (
    os.environ.get("XLA_FLAGS", "") + " --xla_disable_hlo_passes=while-loop-invariant-code-motion"
).strip()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")


# The heaviest modules first (seconds of one worker's time, measured 2026-12-22 on the 2-core machine,
# compilation included). The workers take whole modules (pyproject: --dist loadfile), so that a
# module's tests share its fixtures and compiled structures on one worker; starting with these the
# two workers finish together on the short modules. Only the order: a module missing here runs after.
HEAVY_FIRST = (
    "test_sharp.py",  # 230 (2026-12-24: its frictional and ring-down tests compile for 96 and 75 s)
    "test_implicit.py",  # 128
    "test_resonance.py",  # 120
    "test_tip_load.py",  # 116
    "test_cli.py",  # 103
    "test_dynamics.py",  # 99
    "test_docs.py",  # 94
    "test_kinetics_dynamics.py",  # 92
    "test_sharp_rate.py",  # 86 (2026-12-24)
    "test_study.py",  # 66
    "test_reliability.py",  # 45
    "test_tip_load_methods.py",  # 39
)


def pytest_collection_modifyitems(items):
    rank = {name: k for k, name in enumerate(HEAVY_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(HEAVY_FIRST)))
