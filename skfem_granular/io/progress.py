"""Progress lines of a running job (stderr).
"""
from __future__ import annotations

import sys
import time
import numpy as np


class Progress:
    """One line to stderr every ``every`` steps (and on :meth:`done`).

    >>> p = Progress("pure-shear_s1_a0", every=10)
    >>> p.update(step, tau=0.3, gamma=1e-4)   # doctest: +SKIP
    """

    def __init__(self, label: str = "", every: int = 10, stream=None, enabled: bool = True):
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ValueError(f"every must be an integer >= 1, got {every!r}")
        self.label = label
        self.every = every
        self.stream = stream
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self.last_step = None

    def _out(self):
        return self.stream if self.stream is not None else sys.stderr

    @staticmethod
    def _fields(fields):
        parts = []
        for k, v in fields.items():
            if isinstance(v, (float, np.floating)):
                parts.append(f"{k}={float(v):.4g}")
            else:
                parts.append(f"{k}={v}")
        return " ".join(parts)

    def update(self, step: int, force: bool = False, **fields) -> bool:
        """Print a line if ``step`` is a multiple of ``every`` (or ``force``).
        Returns whether a line was printed."""
        self.last_step = step
        if not self.enabled or not (force or step % self.every == 0):
            return False
        el = time.perf_counter() - self.t0
        head = f"[{self.label}] " if self.label else ""
        print(f"{head}step {step} {self._fields(fields)} ({el:.1f} s)".rstrip(),
              file=self._out(), flush=True)
        return True

    def done(self, message: str = "done", **fields) -> None:
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        head = f"[{self.label}] " if self.label else ""
        extra = self._fields(fields)
        print(f"{head}{message}{' ' + extra if extra else ''} after {self.last_step} steps "
              f"({el:.1f} s)", file=self._out(), flush=True)


def print_progress(label: str, step: int, stream=None, **fields) -> None:
    """Print one progress line now (see :class:`Progress` for throttling)."""
    Progress(label, every=1, stream=stream).update(step, force=True, **fields)
