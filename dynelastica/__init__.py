"""dynelastica: statics and dynamics of phase-transforming elastica for thick multiwalled carbon
nanotubes (Arroyo & Arias 2008), in JAX.

Units everywhere: length nm, energy aJ, time ps, force nN (= aJ/nm), moment aJ, mass zg.

The public API is everything listed in ``__all__`` (docs/api.md); ``dynelastica.resonance`` holds the
resonance tools. Names are imported on first use, so ``import dynelastica`` (and the command line's
``--help``) does not start JAX; the first use of a name imports JAX with float64 enabled
(``jax_enable_x64``): the accuracy the library claims, and its eigenproblems, need it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from ._version import __version__ as __version__

#: public name → the private module that defines it (layers of docs/architecture.md, bottom up)
_EXPORTS: dict[str, str] = {
    # errors and status
    "DynelasticaError": "_errors",
    "SceneError": "_errors",
    "SolverError": "_errors",
    "Status": "_status",
    # JAX set-up
    "set_compilation_cache": "_jax",
    "compilation_cache_dir": "_jax",
    # tubes, bending and kinetic laws
    "Tube": "_tube",
    "AbstractBendingLaw": "_bending.base",
    "HarmonicBending": "_bending.harmonic",
    "PhaseTransformingBending": "_bending.phase_transforming",
    "LAW_NAMES": "_material",
    "QuasiStaticMaterial": "_material",
    "material": "_material",
    "kinetic_law": "_material",
    "law_names": "_material",
    # the beam
    "HermiteMesh": "_beam.mesh",
    "Beam": "_beam.beam",
    "AbstractSupport": "_beam.supports",
    "Clamped": "_beam.supports",
    "SymmetryPlane": "_beam.supports",
    "Free": "_beam.supports",
    "PhaseKinetics": "_beam.phase",
    "SharpBoundary": "_beam.sharp",
    "phase_boundaries": "_beam.phase",
    "Modes": "_beam.modal",
    "modal_analysis": "_beam.modal",
    # loads and time functions
    "AbstractLoad": "_loads.loads",
    "NodalForce": "_loads.loads",
    "NodeSpring": "_loads.loads",
    "DistributedForce": "_loads.loads",
    "PointForceAtAbscissa": "_loads.loads",
    "PrescribedDeflectionAtAbscissa": "_loads.loads",
    "deflection_at_abscissa": "_loads.loads",
    "AbstractTimeFunction": "_loads.time_functions",
    "Constant": "_loads.time_functions",
    "PiecewiseLinear": "_loads.time_functions",
    "Harmonic": "_loads.time_functions",
    "Chirp": "_loads.time_functions",
    # static problems
    "LoadPath": "_static.path",
    "AbstractStaticProblem": "_static.base",
    "PathSolution": "_static.base",
    "Shapes": "_static.base",
    "UniformMoment": "_static.uniform_moment",
    "Cantilever": "_static.cantilever",
    "ThreePoint": "_static.cantilever",
    "TipLoad": "_static.tip_load",
    "Forest": "_static.forest",
    "SizeEffectEntry": "_static.size_effect",
    "size_effect": "_static.size_effect",
    "solve_static": "_scene.run_static",
    # the dynamic beam
    "MechanicalSystem": "_dynamics.system",
    "MechanicalTerm": "_dynamics.system",
    "State": "_dynamics.system",
    "AbstractMechanicalSolver": "_dynamics.system",
    "VelocityVerlet": "_dynamics.verlet",
    "ImplicitMidpoint": "_dynamics.implicit",
    "solver_from_name": "_dynamics.solvers",
    "reuses_newton_matrix": "_dynamics.solvers",
    "default_step": "_dynamics.solvers",
    "choose_solver": "_dynamics.solvers",
    "SolverChoice": "_dynamics.solvers",
    "simulate": "_dynamics.simulate",
    "initial_state": "_dynamics.simulate",
    "stable_step": "_dynamics.simulate",
    "Trajectory": "_dynamics.simulate",
    "energy_balance": "_dynamics.simulate",
    "relative_imbalance": "_dynamics.simulate",
    "stability_limit": "_dynamics.guards",
    "ENERGY_TOLERANCE": "_dynamics.guards",
    "mode_state": "_dynamics.initial",
    "relax_axial": "_dynamics.initial",
    "static_equilibrium": "_dynamics.initial",
    "transverse_modes": "_dynamics.initial",
    "dynamic_beam": "_dynamics.build",
    "AbstractDynamicProblem": "_dynamics.problems",
    "DynamicCantilever": "_dynamics.problems",
    "DynamicThreePoint": "_dynamics.problems",
    "DynamicTipLoad": "_dynamics.problems",
    # results
    "StaticResult": "_results.static",
    "StudyResult": "_results.static",
    "DynamicResult": "_results.dynamic",
    "ResonanceResult": "_results.resonance",
    # scenes, files, figures
    "Scene": "_scene.schema",
    "parse_scene": "_scene.parse",
    "load_scene": "_scene.parse",
    "solve_scene": "_scene.solve",
    "Study": "_scene.study",
    "StudyAxis": "_scene.study",
    "parse_study": "_scene.study",
    "load_study": "_scene.study",
    "StudyRun": "_results.study",
    "solve_study": "_study.run",
    "save": "_save",
    "load": "_load",
    "summary": "_report",
    "figures": "_plot",
    "save_figures": "_plot",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'dynelastica' has no attribute {name!r}")
    if module not in ("_errors", "_status"):  # the light ones; the others build arrays
        importlib.import_module("._jax", __name__)
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:  # static analysers and IDEs see the names eagerly
    from ._beam.beam import Beam as Beam
    from ._dynamics.build import dynamic_beam as dynamic_beam
    from ._dynamics.simulate import simulate as simulate
    from ._scene.parse import parse_scene as parse_scene
    from ._scene.solve import solve_scene as solve_scene
    from ._tube import Tube as Tube
