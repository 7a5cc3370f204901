"""Subprocesses of the interruption tests (Ctrl-C, SIGKILL, resume).

``default_sigint`` is the ``preexec_fn`` of every CLI or script the tests interrupt: the child
starts with SIGINT at its default disposition, so Python turns the test's SIGINT into a
``KeyboardInterrupt`` whatever the test process inherited or was left with by an earlier test in
the same worker (an ignored SIGINT is inherited across exec, and the child then ran to the end
and exited 0: seen in a full ``-n 2`` run, never in the files alone)."""
from __future__ import annotations

import signal


def default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
