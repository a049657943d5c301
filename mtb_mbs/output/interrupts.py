"""Ctrl-C and SIGTERM inside native solvers.

Exudyn calls back into Python (user functions) many times per step; a
``KeyboardInterrupt`` raised inside one is reported by Exudyn as a failed user
function and the solver stops with "DYNAMIC SOLVER FAILED" — which reads as a
diverged simulation. Inside :func:`interrupts_deferred` the two signals only
set a flag; the caller's step callback polls it (:func:`interrupt_requested`) and stops
the solver cleanly, and on leaving the block a ``KeyboardInterrupt`` is raised
(also when the stopped solver raised something else).
"""
from __future__ import annotations

import contextlib
import signal
import threading
from dataclasses import dataclass


@dataclass
class InterruptFlag:
    requested: bool = False
    signum: int | None = None


_ACTIVE: list[InterruptFlag] = []


def caused_by_interrupt(exc: BaseException | None) -> bool:
    """True if ``exc`` is a KeyboardInterrupt or was raised because of one: a signal that arrives
    inside a compiled numba call surfaces as ``SystemError`` ("returned a result with an
    exception set") whose cause chain ends in the KeyboardInterrupt."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def interrupt_requested() -> bool:
    """True inside :func:`interrupts_deferred` once SIGINT/SIGTERM arrived (for step callbacks)."""
    return any(f.requested for f in _ACTIVE)


@contextlib.contextmanager
def interrupts_deferred():
    """Yields an :class:`InterruptFlag`; SIGINT/SIGTERM set it instead of raising inside the block."""
    flag = InterruptFlag()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, frame):
        flag.requested = True
        flag.signum = signum

    old = {}
    _ACTIVE.append(flag)
    for s in (signal.SIGINT, signal.SIGTERM):
        h = signal.getsignal(s)
        if h is signal.SIG_IGN:          # e.g. started in the background by a shell: keep ignoring
            continue
        old[s] = h
        signal.signal(s, handler)

    def restore():
        for s, h in old.items():
            signal.signal(s, h)
        if flag in _ACTIVE:
            _ACTIVE.remove(flag)

    try:
        yield flag
    except BaseException:
        restore()
        if flag.requested:
            raise KeyboardInterrupt from None
        raise
    restore()
    if flag.requested:
        raise KeyboardInterrupt
