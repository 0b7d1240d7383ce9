"""How a solve ended: one enumeration carried by every result, written to every file, and mapped to
the command line's exit code in one place (docs/results.md, "Status").

Cf. diffrax's ``RESULTS``: a result carries its code, and a caller decides whether a failure raises.
"""

from __future__ import annotations

import enum


class Status(enum.StrEnum):
    """The outcome of a solve. A ``str``: ``result.status == "complete"`` reads naturally.

    - ``complete``: every requested point was computed, and its checks passed.
    - ``incomplete``: the run went to its end, but some requested points (a path point, an amplitude,
      a bias, a reference curve's point) have no value (NaN in the file); the message names them.
    - ``failed``: the solve stopped early (no equilibrium, a solver that did not converge, max_steps);
      what was computed before it is kept.
    - ``diverged``: a dynamic run blew up (non-finite or runaway state); the valid prefix is kept.
    - ``inaccurate``: computed to the end, but an accuracy check (the energy audit) failed.
    - ``interrupted``: stopped by the user (Ctrl-C); the valid prefix is kept.
    """

    COMPLETE = "complete"
    INCOMPLETE = "incomplete"
    FAILED = "failed"
    DIVERGED = "diverged"
    INACCURATE = "inaccurate"
    INTERRUPTED = "interrupted"

    @property
    def exit_code(self) -> int:
        """The CLI's exit code for a run that wrote its file (2, a malformed scene, writes none)."""
        return EXIT_CODES[self]


#: exit code of ``dynelastica run`` per status (docs/scenes.md, "Exit codes")
EXIT_CODES: dict[Status, int] = {
    Status.COMPLETE: 0,
    Status.INCOMPLETE: 1,
    Status.FAILED: 1,
    Status.DIVERGED: 1,
    Status.INACCURATE: 1,
    Status.INTERRUPTED: 130,
}
#: exit code of a malformed scene or an unusable output path (nothing is written)
USAGE_EXIT_CODE = 2

_SEVERITY = (
    Status.COMPLETE,
    Status.INCOMPLETE,
    Status.INACCURATE,
    Status.FAILED,
    Status.DIVERGED,
    Status.INTERRUPTED,
)


def worst(*statuses: Status) -> Status:
    """The most severe of several statuses (a scene's status from those of its parts)."""
    return max(statuses, key=_SEVERITY.index, default=Status.COMPLETE)
