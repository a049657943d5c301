"""What native libraries print on the process's standard output.

LAPACK/OpenBLAS (``xerbla``: "** On entry to DGEHRD parameter number 2 had an
illegal value") and Exudyn ("DYNAMIC SOLVER FAILED", hints) write to file
descriptor 1 directly, past ``sys.stdout``: into a table or the ``--json``
output of a command. :func:`native_stdout_captured` points descriptor 1 at a
temporary file for the duration of a block while Python's own ``print``
keeps going to the real standard output; :func:`native_messages` turns what
was caught into one-line messages for the user.
"""
from __future__ import annotations

import contextlib
import ctypes
import os
import re
import sys
import tempfile
from dataclasses import dataclass


@dataclass
class Captured:
    text: str = ""


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


@contextlib.contextmanager
def native_stdout_captured():
    """Capture writes to file descriptor 1 by native code; yields a :class:`Captured`
    whose ``text`` is filled on exit. Python-level ``sys.stdout`` is unaffected."""
    out = Captured()
    try:
        sys.stdout.flush()
        py_on_fd1 = sys.stdout.fileno() == 1
    except (AttributeError, OSError, ValueError):
        py_on_fd1 = False           # e.g. pytest's capture: sys.stdout is not fd 1
    _flush_c_stdio()
    saved = os.dup(1)
    tmp = tempfile.TemporaryFile()
    old_stdout = sys.stdout
    if py_on_fd1:
        sys.stdout = open(os.dup(saved), "w", encoding=old_stdout.encoding, errors=old_stdout.errors,
                          buffering=1 if old_stdout.line_buffering else -1, closefd=True)
    os.dup2(tmp.fileno(), 1)
    try:
        yield out
    finally:
        _flush_c_stdio()
        if py_on_fd1:
            try:
                sys.stdout.flush()
            finally:
                sys.stdout.close()
                sys.stdout = old_stdout
        os.dup2(saved, 1)
        os.close(saved)
        tmp.seek(0)
        out.text = tmp.read().decode("utf-8", errors="replace")
        tmp.close()


_LAPACK = re.compile(r"On entry to\s+(\w+)\s+parameter number\s+(\d+)\s+had an illegal value", re.I)
_BOILERPLATE = re.compile(r"^\s*(\*+|use showHints=True to show helpful information|"
                          r"DYNAMIC SOLVER FAILED:?|STATIC SOLVER FAILED:?)\s*$")


def native_messages(text: str) -> list[str]:
    """One-line messages for what native code printed (LAPACK argument errors explained,
    Exudyn's solver-failure banner dropped: the failure itself is reported as an error)."""
    msgs = []
    seen = set()
    for m in _LAPACK.finditer(text):
        key = (m.group(1).upper(), m.group(2))
        if key in seen:
            continue
        seen.add(key)
        msgs.append(f"LAPACK routine {key[0]} rejected argument {key[1]} as illegal: a matrix of the "
                    "model held NaN/inf or degenerate values (check the parameters for non-physical "
                    "values); results computed from it are not valid")
    rest = [ln.strip() for ln in _LAPACK.sub("", text).splitlines()
            if ln.strip() and not _BOILERPLATE.match(ln) and not ln.strip().startswith("**")]
    if rest:
        msgs.append("native library output: " + " | ".join(rest[:10]) + (" | ..." if len(rest) > 10 else ""))
    return msgs
