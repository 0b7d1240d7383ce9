"""A second process that draws a results file's figures, started by ``dynelastica run`` before it
imports JAX: matplotlib is imported and its fonts loaded there while the command line imports JAX and
solves, and only the drawing is left once the file is written.

Measured (runs/cantilever_cycle_energetic.toml, second run on a warm compilation cache, 2-core
machine): the three figures cost the command 1.0–1.2 s drawn in-process (0.47 s of it importing
matplotlib.figure, ~0.1 s its first text), against the ~0.6 s of the drawing alone. The worker never
imports JAX (``dynelastica._plot`` does not), and it writes exactly what :func:`save_figures` writes:
it calls it. Protocol, one line each way: the results path (an empty line: exit), then a JSON reply
``{"written": [paths]}`` or ``{"error": message, "kind": "DynelasticaError" or the OSError's class
name, "args": …}``.

Anything that goes wrong with the process itself (it cannot start, it died, its reply is not JSON)
is not an error of the run: :meth:`FigureWorker.draw` then draws in-process, as without a worker.
"""

from __future__ import annotations

import builtins
import contextlib
import json
import os
import pathlib
import signal
import subprocess
import sys

from .._errors import DynelasticaError


class FigureWorker:
    """The worker process, started at once; :meth:`draw` hands it a results file, :meth:`close` ends
    it (also when it was never used)."""

    def __init__(self):
        # this very package first on the worker's path, and not the working folder (-P): the parent
        # may have found it by its sys.path, and a folder named dynelastica in the working folder
        # would otherwise be imported instead (found in review)
        root = str(pathlib.Path(__file__).resolve().parents[2])
        path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
        try:
            self.process = subprocess.Popen(
                [sys.executable, "-P", "-m", "dynelastica._plot.worker"],
                env={**os.environ, "PYTHONPATH": path},
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                text=True,  # its stderr is the command's: matplotlib's warnings, a traceback
            )
        except OSError:  # no second process here: draw in-process
            self.process = None

    def draw(self, path) -> list[pathlib.Path]:
        """``save_figures(path)``, in the worker; raises what it raises there."""
        reply = self._ask(str(path)) if self.process is not None else None
        if reply is None or not ("written" in reply or "error" in reply):
            from . import save_figures

            return save_figures(path)
        if "error" in reply:
            kind = getattr(builtins, str(reply.get("kind")), None)
            if isinstance(kind, type) and issubclass(kind, OSError):  # FileNotFoundError, …
                raise kind(*reply["args"]) if reply.get("args") else kind(reply["error"])
            raise DynelasticaError(reply["error"])
        return [pathlib.Path(p) for p in reply["written"]]

    def _ask(self, line: str) -> dict | None:
        try:
            answer, _ = self.process.communicate(line + "\n", timeout=600)
        except (OSError, ValueError, subprocess.TimeoutExpired):
            return None
        finally:  # also on an interrupt: the worker does not outlive the question
            self.close()
        try:
            reply = json.loads(answer)
        except ValueError:
            return None
        return reply if isinstance(reply, dict) else None

    def close(self) -> None:
        """End the worker (idempotent): end of input, an interrupt (so that matplotlib, should it be
        writing its font list, releases its lock file), then a kill if it does not go."""
        process, self.process = self.process, None
        if process is None:
            return
        with contextlib.suppress(OSError):
            process.stdin.close()
        if process.poll() is None:
            with contextlib.suppress(OSError):
                process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        with contextlib.suppress(OSError):
            process.stdout.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _warm() -> None:
    """Import matplotlib's figure and Agg canvas and draw one text: the fonts are loaded."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1, 1))
    fig.text(0.5, 0.5, "κ")
    FigureCanvasAgg(fig).draw()


def main() -> int:
    try:
        from . import save_figures

        _warm()
        line = sys.stdin.readline().strip()
    except KeyboardInterrupt:  # ended by FigureWorker.close (or a Ctrl-C) before any drawing
        return 130
    if not line:
        return 0
    try:
        reply = {"written": [str(p) for p in save_figures(line)]}
    except KeyboardInterrupt:  # the command was interrupted while drawing
        return 130
    except DynelasticaError as error:
        reply = {"error": str(error), "kind": "DynelasticaError"}
    except OSError as error:
        args = [error.errno, error.strerror, error.filename] if error.errno is not None else []
        reply = {
            "error": str(error),
            "kind": type(error).__name__,
            "args": [a for a in args if a is not None],
        }
    sys.stdout.write(json.dumps(reply) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
