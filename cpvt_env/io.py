"""Output files that are never half-written, and output directories that are
never mixed up between runs.

Every writer here writes to a temporary file in the target's directory, flushes
and ``fsync``s it, then renames it over the target with ``os.replace`` (atomic
on POSIX and Windows within one file system): a reader sees the old file or the
new one, never a splice, and a crash leaves at most a ``.tmp-*`` file behind.

``prepare_out_dir`` is the guard every command runs *before* its work: it checks
that ``--out`` can be created and written, refuses a directory that holds
another run's results (unless ``overwrite``/``resume``), and takes a lock file
so two commands cannot write into one directory at once.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path

from .errors import InputError

LOCK_NAME = ".cpvt.lock"
MARKER_NAME = ".cpvt-run.json"  # which command wrote the directory (one small JSON)
_UMASK = os.umask(0)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yields a temporary path beside ``path``; on success it is fsynced and renamed
    to ``path``, on an exception it is removed. ``suffix`` (default: ``path``'s own)
    keeps the extension that writers such as ``savefig`` and ``np.savez`` look at."""
    path = Path(path)
    suffix = path.suffix if suffix is None else suffix
    fd, tmp = tempfile.mkstemp(prefix=f".tmp-{path.name[:40]}-", suffix=suffix, dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; the result gets ordinary permissions
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def _fsync_dir(d: Path) -> None:
    with contextlib.suppress(OSError):  # not every platform/file system allows it
        fd = os.open(d, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_bytes(path, data: bytes) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path, text: str) -> Path:
    return write_bytes(path, text.encode("utf-8"))


def write_json(path, obj, **kw) -> Path:
    kw.setdefault("indent", 2)
    return write_text(path, json.dumps(obj, **kw))


def write_npz(path, compressed: bool = False, **arrays) -> Path:
    import numpy as np

    with atomic_path(path, ".npz") as tmp:
        (np.savez_compressed if compressed else np.savez)(tmp, **arrays)
    return Path(path)


def write_csv_array(path, array, **savetxt_kw) -> Path:
    """``np.savetxt`` through a temporary file."""
    import numpy as np

    with atomic_path(path) as tmp:
        np.savetxt(tmp, array, **savetxt_kw)
    return Path(path)


def savefig(fig, path, **kw) -> Path:
    """``fig.savefig`` through a temporary file with the same extension (the format)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **kw)
    return Path(path)


def torch_save(obj, path) -> Path:
    import torch

    with atomic_path(path) as tmp:
        torch.save(obj, tmp)
    return Path(path)


# ----------------------------------------------------------------------------- output directories
def check_writable_dir(out, option: str = "--out") -> Path:
    """Creates ``out`` if needed and checks a file can be written there; one-line
    ``InputError`` naming the option otherwise (existing file, read-only, name too long)."""
    out = Path(out)
    try:
        if out.exists() and not out.is_dir():
            raise InputError(f"{option} {out}: exists and is not a directory")
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".tmp-probe-", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{option} {out}: cannot write there ({exc.strerror or exc})") from None
    return out


class OutDirLock:
    """A lock file (``O_CREAT | O_EXCL``) holding the owner's pid; a lock whose
    process is gone is taken over. ``release()`` removes it."""

    def __init__(self, out: Path, command: str, option: str = "--out"):
        self.path = Path(out) / LOCK_NAME
        self.held = False
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                owner, started = _lock_owner(self.path)
                if owner is not None and _alive(owner) and (started is None or started == _proc_start(owner)):
                    raise InputError(f"{option} {out}: another command (pid {owner}) is writing there; "
                                     f"wait for it or choose another {option} (if none is, delete "
                                     f"{self.path})") from None
                with contextlib.suppress(OSError):  # stale: its process is gone
                    os.unlink(self.path)
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(json.dumps({"pid": os.getpid(), "start": _proc_start(os.getpid()), "command": command}))
            self.held = True
            return
        raise InputError(f"{option} {out}: could not take the lock file {self.path.name}")

    created = False  # whether the guard made the directory (removed again if the command wrote nothing)
    command = ""

    def commit(self) -> None:
        """Marks the directory as holding this command's results (after they are written)."""
        write_json(self.path.parent / MARKER_NAME, {"command": self.command})

    def release(self) -> None:
        if self.held:
            with contextlib.suppress(OSError):
                os.unlink(self.path)
            self.held = False
            if self.created:
                with contextlib.suppress(OSError):  # only if still empty: a refused command leaves nothing
                    self.path.parent.rmdir()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def _lock_owner(path: Path):
    """(pid, process start time or None) of a lock file; (None, None) when unreadable."""
    try:
        d = json.loads(path.read_text())
        return int(d["pid"]), d.get("start")
    except (OSError, ValueError, KeyError, TypeError):
        return None, None


def _proc_start(pid: int):
    """The process's start time in clock ticks since boot (Linux /proc), or None: a pid reused
    by another process (after a restart) has another start time, so its lock is stale."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return int(fh.read().rsplit(")", 1)[1].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def prepare_out_dir(out, command: str, *, overwrite: bool = False, resume: bool = False,
                    option: str = "--out") -> OutDirLock:
    """The guard a command runs before any work: ``out`` writable, not another run's
    results (a non-empty directory, unless ``overwrite`` or ``resume``; a directory
    this same command wrote before counts as another run too), and locked.
    Returns the lock: ``commit()`` it once the results are written (that marks the
    directory as this command's), then ``release()`` it."""
    try:
        existed = Path(out).is_dir()
    except OSError:  # e.g. a name too long: check_writable_dir says so
        existed = False
    out = check_writable_dir(out, option)
    lock = OutDirLock(out, command, option)
    lock.created, lock.command = not existed, command
    try:
        others = [p for p in out.iterdir() if p.name not in (LOCK_NAME,) and not p.name.startswith(".tmp-")]
        if others and resume and not overwrite:  # resume continues this command's own run, nothing else
            marker = out / MARKER_NAME
            prev = command
            with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
                prev = json.loads(marker.read_text())["command"]
            if prev != command:
                raise InputError(f"{option} {out}: holds the results of a 'cpvt {prev}' run, not of "
                                 f"'cpvt {command}'; --resume continues a run of the same command")
        if others and not (overwrite or resume):
            marker = out / MARKER_NAME
            what = "another run's results"
            if marker.is_file():
                with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
                    what = f"the results of a 'cpvt {json.loads(marker.read_text())['command']}' run"
            hint = "--overwrite" + (" or --resume" if command == "train" else "")
            raise InputError(f"{option} {out}: holds {what} ({len(others)} entries); "
                             f"pass {hint} or choose an empty directory")
    except BaseException:
        lock.release()
        raise
    return lock


def csv_text(header, rows) -> str:
    """CSV text (RFC 4180 quoting: a field with a comma, quote or newline stays one field)."""
    import csv
    import io as _io

    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([str(h) for h in header])
    w.writerows([[str(v) for v in row] for row in rows])  # str() as before: None stays "None"
    return buf.getvalue()
