"""The schema of a scene: validated, typed tables (docs/scenes.md). Plain data: parsing fills it
(``parse.py``), the runs read it; the results layer stores it in every result."""

from __future__ import annotations

import dataclasses
from typing import Any

from .._static.path import LoadPath
from .._tube import Tube


@dataclasses.dataclass(frozen=True)
class SizeEffectStudy:
    """Self-similar three-point bending over tubes (docs/model.md §5): ℓ = span_ratio·b,
    central deflection from 0 to max_deflection_ratio·ℓ in ``points`` steps."""

    tubes: tuple[Tube, ...]
    span_ratio: float = 8.0
    max_deflection_ratio: float = 0.3
    points: int = 200


@dataclasses.dataclass(frozen=True)
class DistributedLoadSpec:
    """``[distributed_load]``: a uniform force per length (nN/nm) along ``direction``: either the
    piecewise-linear ``magnitude`` vertices traversed over the duration, or a harmonic
    offset + amplitude·sin(ω t + phase)."""

    direction: tuple[float, float] = (0.0, 1.0)
    magnitude: tuple[float, ...] | None = None
    amplitude: float = 0.0
    angular_frequency: float = 0.0
    offset: float = 0.0
    phase: float = 0.0


@dataclasses.dataclass(frozen=True)
class ResonanceSpec:
    """``[resonance]``: frequency (and damping) at each tip amplitude (nm), docs/resonance.md §6."""

    amplitudes: tuple[float, ...] = ()
    method: str = "auto"
    periods: float = 6.0
    cycles: int = 2
    harmonic_reference: bool = True
    modes: int | None = None
    biases: tuple[float, ...] = ()


@dataclasses.dataclass(frozen=True)
class DriveSpec:
    """``[drive]``: a harmonic uniform force of ``force_amplitude`` nN/nm swept over
    ``frequency_range`` (rad/ps) at ``sweep_rate`` (rad/ps²) or over ``duration`` ps, up then down."""

    force_amplitude: float
    frequency_range: tuple[float, float]
    sweep_rate: float | None = None
    duration: float | None = None
    direction: tuple[float, float] = (0.0, 1.0)
    points: int = 200


@dataclasses.dataclass(frozen=True)
class DynamicSpec:
    """The dynamic tables of a scene (docs/scenes.md, "Dynamic scenes")."""

    elements: int = 16
    duration: float = 0.0
    damping: float = 0.0
    dt: float | None = None
    solver: str = "auto"
    rtol: float = 1e-8
    atol: float = 1e-10
    saves: int = 1001
    max_steps: int | None = None
    contact_stiffness: float | None = None
    progress: bool = True
    allow_unstable_step: bool = False
    energy_tolerance: float = 1e-3
    boundaries: str = "cells"
    initial_shape: str = "rest"
    initial_mode: int = 1
    tip_amplitude: float = 0.0
    modes: int = 0
    distributed: DistributedLoadSpec | None = None
    resonance: ResonanceSpec | None = None
    drive: DriveSpec | None = None


@dataclasses.dataclass(frozen=True)
class Scene:
    """A validated scene. ``text`` is the TOML source (stored in every results file)."""

    problem: str
    law: str
    tube: Tube | None
    geometry: dict[str, Any]
    path: LoadPath | None
    harmonic_reference: bool
    shapes: tuple[int, ...] | None
    figures: bool
    study: SizeEffectStudy | None
    text: str
    title: str = ""
    mode: str = "static"
    dynamic: DynamicSpec | None = None
    #: the [kinetics] table: the law's parameters (and ``nucleation``, dynamic scenes)
    kinetics: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def law_parameters(self) -> dict[str, Any]:
        """The kinetic law's constructor arguments (the [kinetics] table without ``nucleation``)."""
        return {k: v for k, v in self.kinetics.items() if k != "nucleation"}
