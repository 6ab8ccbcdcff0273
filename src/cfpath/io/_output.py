"""Crash-safe output folders for the command line (nothing in the library imports this module).

:class:`OutputFolder` gives a run one temporary folder, ``.<out>.cfpath-tmp-<pid>``, next to ``--out`` (in the
nearest folder that exists: the missing parents of ``--out`` are created only when the run succeeds). The run writes
there; on success the folder replaces ``--out`` with two renames. Whatever else happens, the temporary folder goes:

- an exception, Ctrl-C, SIGTERM or SIGHUP: removed before the process exits (the signals become :class:`Interrupted`);
- SIGKILL or a power cut: the next run in the same folder removes every ``.*.cfpath-tmp-<pid>`` /
  ``.*.cfpath-old-<pid>`` that carries cfpath's marker and whose process ``<pid>`` is gone.

Concurrent runs on one ``--out`` take an exclusive ``fcntl.flock`` on ``.<out>.<hash>.cfpath-lock`` before they
touch anything: the second one stops at once with an :class:`~cfpath.errors.OutputError` naming the first one's pid,
and leaves nothing. The lock file is removed by the run that holds it.

An existing ``--out`` is replaced only if cfpath wrote it: it holds the manifest ``.cfpath-output`` (the list of the
files cfpath wrote there) and nothing else. A folder with any other file in it, a folder holding an input of the run,
the working folder or one of its parents, or a previous output that cannot be removed (read-only) is refused before
any planning, with a one-line :class:`~cfpath.errors.OutputError`.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import re
import shutil
import signal
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path

from ..errors import OutputError

__all__ = ["MARKER", "Interrupted", "OutputFolder", "handle_signals"]

#: The manifest cfpath writes in every output folder: JSON ``{"written_by": "cfpath", "files": [relative paths]}``.
MARKER = ".cfpath-output"
_TMP_MARKER = ".cfpath-temporary"
_LEFTOVER = re.compile(r"^\..+\.cfpath-(tmp|old)-(\d+)$")
_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP", "SIGINT") if hasattr(signal, name))
#: File kinds an output of cfpath versions without a manifest held (their marker was plain text).
_LEGACY_SUFFIXES = {".csv", ".json", ".png", ".html", ".txt"}


class Interrupted(BaseException):
    """SIGTERM, SIGHUP or SIGINT arrived; raised in the main thread so that clean-up code runs.

    Attributes:
        signum: The signal number.
    """

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


@contextlib.contextmanager
def handle_signals() -> Iterator[None]:
    """Turn SIGTERM, SIGHUP and SIGINT into :class:`Interrupted` within the block (the first one only: a second
    signal during the clean-up is ignored so that the clean-up finishes). The old handlers are restored after."""
    fired: list[int] = []

    def handler(signum, frame):
        if not fired:
            fired.append(signum)
            raise Interrupted(signum)

    if threading.current_thread() is not threading.main_thread():  # only the main thread may set handlers
        yield
        return
    old = {s: signal.signal(s, handler) for s in _SIGNALS}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def sweep_leftovers(folder: Path) -> list[Path]:
    """Remove the temporary and old folders of dead cfpath runs in ``folder``; returns what was removed."""
    removed: list[Path] = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return removed
    for entry in entries:
        match = _LEFTOVER.match(entry.name)
        if not match or not entry.is_dir() or entry.is_symlink() or _alive(int(match.group(2))):
            continue
        if (entry / _TMP_MARKER).is_file() or (entry / MARKER).is_file():
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


def _manifest(folder: Path) -> set[str] | None:
    """The files cfpath says it wrote in ``folder``, or ``None`` without a marker."""
    marker = folder / MARKER
    if not marker.is_file():
        return None
    try:
        data = json.loads(marker.read_text())
        return {str(f) for f in data["files"]}
    except (ValueError, KeyError, TypeError, OSError):  # an older cfpath's plain-text marker
        return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() and p.suffix in _LEGACY_SUFFIXES}


def _files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if not p.is_dir() or p.is_symlink())


def _folders(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_dir() and not p.is_symlink())


def _nearest_existing(path: Path) -> Path:
    while not path.exists():
        path = path.parent
    return path


class OutputFolder:
    """``with OutputFolder(out, protect) as tmp:`` write into ``tmp``; on success it becomes ``out``.

    Args:
        out: The output folder (``--out``).
        protect: Input files of the run: ``out`` must not contain them.

    Raises:
        OutputError: ``out`` may not or cannot be written (checked on entry, before the run does any work), or
            another run is writing it.
    """

    def __init__(self, out: Path, protect: Sequence[Path] = ()) -> None:
        self.out = Path(out).expanduser().resolve()
        self.protect = [Path(p).expanduser().resolve() for p in protect]
        self.stage = _nearest_existing(self.out.parent)
        digest = hashlib.sha1(str(self.out).encode()).hexdigest()[:8]
        self.lock_path = self.stage / f".{self.out.name}.{digest}.cfpath-lock"
        self.tmp = self.stage / f".{self.out.name}.cfpath-tmp-{os.getpid()}"
        self._lock: int | None = None
        self._signals: contextlib.ExitStack | None = None

    # -- checks ----------------------------------------------------------------------------------------------------

    def _check(self) -> None:
        out = self.out
        cwd = Path.cwd().resolve()
        if out == cwd or out in cwd.parents:
            raise OutputError(f"--out {out}: refusing to replace the current folder or one of its parents")
        for path in self.protect:
            if out == path or out in path.parents:
                raise OutputError(f"--out {out}: refusing to replace a folder that holds the input {path}")
        if not os.access(self.stage, os.W_OK | os.X_OK):
            raise OutputError(f"--out {out}: cannot write in {self.stage} (permission denied)")
        if not out.exists() and not out.is_symlink():
            return
        if out.is_symlink() or not out.is_dir():
            raise OutputError(f"--out {out}: exists and is not a folder")
        files = _files(out)
        if not files:
            return
        manifest = _manifest(out)
        if manifest is None:
            raise OutputError(f"--out {out}: exists, is not empty and was not written by cfpath (no {MARKER} in it); "
                              "choose another folder or remove it")
        parents = {str(parent) for f in manifest for parent in Path(f).parents}
        foreign = [f for f in files if f != MARKER and f not in manifest]
        foreign += [f"{d}/" for d in _folders(out) if d not in parents]
        if foreign:
            shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
            raise OutputError(f"--out {out}: holds files cfpath did not write ({shown}); move them out or choose "
                              "another folder")
        for folder in [out, *(p for p in out.rglob("*") if p.is_dir())]:
            if not os.access(folder, os.W_OK | os.X_OK):
                raise OutputError(f"--out {out}: the previous output cannot be removed ({folder} is read-only); "
                                  "make it writable or choose another folder")
        if not os.access(out.parent, os.W_OK | os.X_OK):
            raise OutputError(f"--out {out}: cannot replace it: {out.parent} is read-only")

    # -- lock ------------------------------------------------------------------------------------------------------

    def _acquire(self) -> None:
        while True:
            try:
                fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise OutputError(f"--out {self.out}: cannot create {self.lock_path}: {exc.strerror}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    os.close(fd)
                    raise
                holder = os.read(fd, 32).decode(errors="replace").strip() or "?"
                os.close(fd)
                raise OutputError(f"--out {self.out}: another cfpath run (pid {holder}) is writing it right now; "
                                  "wait for it to finish or choose another folder") from None
            try:  # the holder before us may have removed the file between our open and our flock
                same = os.fstat(fd).st_ino == os.stat(self.lock_path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self._lock = fd
                return
            os.close(fd)

    def _release(self) -> None:
        if self._lock is not None:
            with contextlib.suppress(OSError):
                os.unlink(self.lock_path)
            os.close(self._lock)
            self._lock = None

    # -- context ---------------------------------------------------------------------------------------------------

    def __enter__(self) -> Path:
        self._signals = contextlib.ExitStack()
        self._signals.enter_context(handle_signals())
        try:
            self._acquire()
            sweep_leftovers(self.stage)
            if self.stage != self.out.parent:
                sweep_leftovers(self.out.parent)
            self._check()
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp.mkdir()
            (self.tmp / _TMP_MARKER).write_text("a cfpath run's unfinished output: removed when the run ends\n")
        except BaseException:
            self._abort()
            raise
        return self.tmp

    def _abort(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)
        self._release()
        if self._signals is not None:
            self._signals.close()
            self._signals = None

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self._abort()
            return
        try:
            self._commit()
        except BaseException:
            self._abort()
            raise
        self._release()
        if self._signals is not None:
            self._signals.close()
            self._signals = None

    def _commit(self) -> None:
        out, tmp = self.out, self.tmp
        (tmp / _TMP_MARKER).unlink()
        files = [f for f in _files(tmp) if f != MARKER]
        (tmp / MARKER).write_text(json.dumps({"written_by": "cfpath", "files": files}, indent=1) + "\n")
        blocked = set(_SIGNALS)
        signal.pthread_sigmask(signal.SIG_BLOCK, blocked)  # the swap is not interrupted half-way (pending: after)
        created: list[Path] = []
        old = None
        try:
            parent = out.parent
            while not parent.exists():
                created.append(parent)
                parent = parent.parent
            out.parent.mkdir(parents=True, exist_ok=True)
            if out.exists():
                old = out.with_name(f".{out.name}.cfpath-old-{os.getpid()}")
                out.rename(old)
            try:
                tmp.rename(out)
            except OSError as exc:
                if old is not None:
                    old.rename(out)
                for folder in created:
                    with contextlib.suppress(OSError):
                        folder.rmdir()
                raise OutputError(f"--out {out}: cannot move the new output into place: {exc.strerror}") from None
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, blocked)
