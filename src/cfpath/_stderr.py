"""Capture what C++ libraries print straight to file descriptor 2 (Coal's "eigen: too many iterations in Jacobi
transform." on a degenerate mesh, for instance), so that a clear Python error replaces it instead of following it."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator

__all__ = ["captured_stderr"]


@contextlib.contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Within the block, file descriptor 2 goes to a temporary file; on exit the list holds what was written.

    If the block raises, the captured text is dropped (the exception says what went wrong); if it succeeds, the
    text is written to the real stderr, so nothing a library reports about a *usable* input is lost. Falls back to
    doing nothing where fd 2 cannot be duplicated.
    """
    captured: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:  # pragma: no cover - no fd 2
        yield captured
        return
    with tempfile.TemporaryFile(mode="w+b") as sink:
        with contextlib.suppress(Exception):
            sys.stderr.flush()
        os.dup2(sink.fileno(), 2)
        ok = False
        try:
            yield captured
            ok = True
        finally:
            with contextlib.suppress(Exception):
                sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read().decode(errors="replace")
            captured.append(text)
            if ok and text:
                sys.stderr.write(text)
