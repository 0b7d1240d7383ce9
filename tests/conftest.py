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

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")


# The heaviest modules first (seconds of one worker's time, measured 2026-12-22 on the 2-core machine,
# compilation included). The workers take whole modules (pyproject: --dist loadfile), so that a
# module's tests share its fixtures and compiled structures on one worker; starting with these the
# two workers finish together on the short modules. Only the order: a module missing here runs after.
HEAVY_FIRST = (
    "test_implicit.py",  # 128
    "test_resonance.py",  # 120
    "test_tip_load.py",  # 116
    "test_cli.py",  # 103
    "test_dynamics.py",  # 99
    "test_docs.py",  # 94
    "test_kinetics_dynamics.py",  # 92
    "test_sharp.py",  # 73 (2026-12-23; ran last before, and the suite's tail waited on it)
    "test_study.py",  # 66
    "test_reliability.py",  # 45
    "test_tip_load_methods.py",  # 39
)


def pytest_collection_modifyitems(items):
    rank = {name: k for k, name in enumerate(HEAVY_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(HEAVY_FIRST)))
