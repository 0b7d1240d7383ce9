"""What a dynamic run returns (:class:`Trajectory`) and what it saves at every save time."""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
from jaxtyping import Array, Float

from .._beam.sharp import SharpBoundary, between_steps
from .._beam.sharp import position as sharp_position
from .._status import Status
from .guards import relative_imbalance
from .system import MechanicalSystem, State


class Trajectory(eqx.Module):
    """What a dynamic run saved, at ``time`` (ps).

    Attributes:
        time: save times, ps.
        outputs: name → array (first axis = save times): always ``tip_displacement`` (nm, (n, 2),
            relative to the reference), ``kinetic``, ``elastic``, ``external_work``, ``dissipated``
            (aJ), ``rippled_length`` (nm); plus whatever the caller's ``outputs`` function returned.
        final: the state at the end (or where the run stopped).
        final_time: time reached, ps.
        steps: steps taken.
        result: diffrax's result code (``diffrax.RESULTS.successful`` when complete,
            ``event_occurred`` where the divergence test stopped it).
        status: how the run ended (:class:`Status`): complete, diverged, failed (max_steps or the
            solver), interrupted, or inaccurate (its energy audit above the tolerance).
        message: where and why it stopped, with a remedy ("" when complete).
    """

    time: Float[Array, " n"]
    outputs: dict[str, Array]
    final: State
    final_time: Array
    steps: Array
    result: diffrax.RESULTS
    status: Status = eqx.field(static=True, default=Status.COMPLETE)
    message: str = eqx.field(static=True, default="")

    @property
    def relative_imbalance(self) -> float:
        """The energy audit, :func:`relative_imbalance` of the outputs."""
        return relative_imbalance(self.outputs)


def standard_outputs(system: MechanicalSystem, t, y: State) -> dict[str, Array]:
    beam = system.beam
    out = dict(
        tip_displacement=beam.tip(y.q) - beam.tip(beam.rest()),
        kinetic=system.kinetic_energy(y.p),
        elastic=system.elastic_energy(y.q, y.phase),
        external_work=y.work,
        dissipated=y.dissipated,
        rippled_length=beam.rippled_length(y.q, y.phase),
    )
    if isinstance(y.phase, SharpBoundary):  # its dissipation (f Δs_b, and its remaps at nodes), kept apart
        out.update(
            dissipated=y.dissipated + y.phase_dissipated,
            phase_dissipated=y.phase_dissipated,
            boundary=sharp_position(beam, y.q, y.phase),
        )
    elif y.phase is not None:  # boundary dissipation is part of the total, and also kept apart
        out.update(
            dissipated=y.dissipated + y.phase_dissipated, phase_dissipated=y.phase_dissipated, phase=y.phase
        )
    return out


def _outputs(system, extra, t, y: State) -> dict[str, Array]:
    out = standard_outputs(system, t, y)
    if extra is not None:
        out.update(extra(system, t, y))
    return out


def save_at(system, ts, extra, **kwargs) -> diffrax.SaveAt:
    """diffrax's saves at ``ts`` (and t1, the final state). What each save keeps is the outputs, or
    for a sharp boundary the interpolated state itself: :func:`saved_outputs` turns that into the
    outputs after the solve."""

    def save(t, y, args):
        if isinstance(y.phase, SharpBoundary):
            return y
        return _outputs(system, extra, t, y)

    return diffrax.SaveAt(subs=[diffrax.SubSaveAt(ts=ts, fn=save), diffrax.SubSaveAt(t1=True)], **kwargs)


def saved_outputs(system, extra, ts, saved):
    """The outputs at the save times ``ts`` from what :func:`save_at` saved. A sharp boundary's
    state there is diffrax's linear interpolation between two steps: its boundary is placed at the
    interpolated coordinates (:func:`~dynelastica._beam.sharp.between_steps`) and the outputs are
    evaluated here, in one pass vmapped over the saves. (In the save function diffrax traced it
    five times and put it twice in the graph, the second copy for a run with t0 = t1: measured on
    the 4-element energetic chunk, 5 788 of its 25 187 HLO ops were the saves' boundary, and the
    change took 2 349 off; docs/benchmarks.md, "a smaller split element".) Entries diffrax did not fill (``ts`` not
    finite) come out as whatever they give; the callers keep only the filled ones."""
    if not isinstance(saved, State):
        return saved

    def one(t, y):
        placed = between_steps(system.beam, y.q, y.phase, hold=system.kinetics is not None)
        return _outputs(system, extra, t, eqx.tree_at(lambda y: y.phase, y, placed))

    return jax.vmap(one)(ts, saved)
