"""Output files that are never half-written, output folders written as a unit, strict JSON.

* :func:`atomic_write` / :func:`atomic_path`: a file is written to a temporary file in the
  destination folder, flushed and fsynced, then ``os.replace``-d over the target. A reader sees
  the old file or the new one, never a fragment; a full disk or a Ctrl-C leaves the old file
  intact.
* :class:`OutputFolder`: the files of one run are written into a hidden staging folder
  (``DIR/.partial-<pid>-<random>/``) and moved into ``DIR`` only when the whole run succeeded,
  after the previous run's files that this run does not write again have been removed; then
  ``manifest.json`` (files with sizes and SHA-256, command, package version, git commit,
  dependency versions, time) is written, last. A folder with a ``manifest.json`` whose files
  match is complete (:func:`verify_manifest`); a failed or interrupted run leaves the earlier
  complete set untouched. A lock file (``DIR/.wholebody-cwc.lock``, holding the writer's pid)
  makes a second concurrent run into the same folder refuse at once.
* :func:`dumps_json`: ``allow_nan=False`` JSON; non-finite floats of settings are written as
  ``null`` (trajectories are validated before, so they never reach this).
* :func:`check_output_file` / :func:`check_output_folder`: output paths are validated before any
  work (not empty, not a folder where a file is meant and the reverse, writable).
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import hashlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .exceptions import OutputPathError

MANIFEST_NAME = "manifest.json"
MANIFEST_FORMAT = "wholebody_cwc.manifest"
MANIFEST_VERSION = 1
LOCK_NAME = ".wholebody-cwc.lock"
STAGING_PREFIX = ".partial-"
#: Distributions whose versions a manifest records (those installed).
DEPENDENCIES = (
    "numpy", "scipy", "pin", "placo", "meshcat", "piqp", "clarabel", "proxsuite", "numba",
    "pycddlib-standalone", "matplotlib", "mujoco", "dask", "distributed",
)


# ------------------------------------------------------------------------------ strict JSON
def _finite_or_none(value):
    """``value`` with every non-finite float replaced by None (recursively)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    return value


def dumps_json(data, indent: int | None = 1) -> str:
    """Strict JSON text of ``data`` (NaN / ±Inf floats become ``null``; never ``NaN``)."""
    return json.dumps(_finite_or_none(data), indent=indent, allow_nan=False)


def _reject_constant(name: str):
    raise ValueError(f"{name} is not JSON (strict JSON has no NaN or Infinity)")


def loads_json(text: str):
    """Parse strict JSON (``NaN``, ``Infinity`` are rejected with ValueError)."""
    return json.loads(text, parse_constant=_reject_constant)


# ------------------------------------------------------------------------------ paths
def _nearest_existing(path: Path) -> Path:
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    return probe


def _check_writable_folder(folder: Path, what: str, option: str) -> None:
    existing = _nearest_existing(folder)
    if not existing.is_dir():
        raise OutputPathError(
            f"{what} {folder}: {existing} exists and is not a folder; choose another "
            f"{option}."
        )
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputPathError(
            f"{what} {folder}: {existing} is not writable; choose another {option}."
        )
    # os.access says yes for root on a read-only mount: try it
    try:
        handle, probe = tempfile.mkstemp(prefix=".wbc-probe-", dir=existing)
        os.close(handle)
        os.unlink(probe)
    except OSError as error:
        raise OutputPathError(
            f"{what} {folder}: cannot write into {existing} ({error.strerror}); choose another "
            f"{option}."
        ) from error


def check_output_file(path, what: str = "output file", option: str = "--out") -> Path:
    """Validate a file to be written, before any work; returns it as a Path.

    Raises:
        OutputPathError: empty path, an existing folder, a parent that is a file, or not
            writable.
    """
    if path is None or str(path).strip() == "":
        raise OutputPathError(f"{what} is empty; give a file name with {option}.")
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(
            f"{what} {path} is an existing folder; give a file name with {option} (e.g. "
            f"{path / 'plan.json'})."
        )
    _check_writable_folder(path.parent, what, option)
    return path


def check_output_folder(path, what: str = "output folder", option: str = "--out") -> Path:
    """Validate a folder to be written into, before any work; returns it as a Path.

    Raises:
        OutputPathError: empty path, an existing file, or not writable.
    """
    if path is None or str(path).strip() == "":
        raise OutputPathError(f"{what} is empty; give a folder with {option} (e.g. out/walk).")
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputPathError(
            f"{what} {path} is an existing file; give a folder with {option}, or remove the file."
        )
    _check_writable_folder(path, what, option)
    return path


# ------------------------------------------------------------------------------ atomic files
def _fsync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):
        handle = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(handle)
        finally:
            os.close(handle)


@contextlib.contextmanager
def atomic_path(path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix) that replaces ``path`` on success.

    The caller writes the whole file to the yielded path (``savefig``, ``savez``, ...); when the
    block ends without an exception the file is fsynced and renamed over ``path``; otherwise it is
    removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent
    )
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
        with open(temporary, "rb+") as stream:
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise
    _fsync_folder(path.parent)


def atomic_write(path, data: bytes | str, encoding: str = "utf-8") -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_path`). Returns the path."""
    path = Path(path)
    payload = data.encode(encoding) if isinstance(data, str) else bytes(data)
    with atomic_path(path) as temporary, open(temporary, "wb") as stream:
        stream.write(payload)
    return path


# ------------------------------------------------------------------------------ provenance
def _git_commit() -> str | None:
    source = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(source), "rev-parse", "HEAD"], capture_output=True, text=True,
            timeout=5, check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    commit = out.stdout.strip()
    return commit if out.returncode == 0 and len(commit) == 40 else None


_PROVENANCE: dict = {}


def provenance(command: list[str] | None = None) -> dict:
    """Who wrote a file: command, package version, git commit, dependency versions, time (UTC).

    The static part (versions, commit) is looked up once per process.
    """
    import importlib.metadata

    if not _PROVENANCE:
        versions = {}
        for name in DEPENDENCIES:
            with contextlib.suppress(importlib.metadata.PackageNotFoundError):
                versions[name] = importlib.metadata.version(name)
        try:
            package = importlib.metadata.version("wholebody_cwc")
        except importlib.metadata.PackageNotFoundError:  # pragma: no cover - source tree
            package = None
        _PROVENANCE.update(
            package="wholebody_cwc", package_version=package, git_commit=_git_commit(),
            python=sys.version.split()[0], dependencies=versions,
        )
    return {
        **_PROVENANCE,
        "command": list(sys.argv if command is None else command),
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }


def sha256_of(path) -> str:
    """SHA-256 hex digest of a file."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


# ------------------------------------------------------------------------------ interrupts
_INTERRUPTS: list[int] = []


def note_interrupt(number: int = signal.SIGINT) -> None:
    """Record an interrupt (the CLI's signal handler calls it before raising KeyboardInterrupt).

    A KeyboardInterrupt raised inside a C callback (numba's compiler cache, for one) is
    swallowed by Python; the record makes :class:`OutputFolder` refuse to commit anyway.
    """
    _INTERRUPTS.append(number)


def interrupted() -> bool:
    """Whether an interrupt was recorded by :func:`note_interrupt`."""
    return bool(_INTERRUPTS)


# ------------------------------------------------------------------------------ folders
def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def read_manifest(folder) -> dict | None:
    """The folder's manifest, or None if there is none or it is not a valid manifest."""
    path = Path(folder) / MANIFEST_NAME
    try:
        data = loads_json(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT:
        return None
    return data


def verify_manifest(folder) -> list[str]:
    """Problems of a folder's file set (empty list: complete, every file as the manifest says)."""
    folder = Path(folder)
    manifest = read_manifest(folder)
    if manifest is None:
        return [f"{folder}: no valid {MANIFEST_NAME}: the file set is incomplete or not ours"]
    problems = []
    for entry in manifest.get("files", []):
        path = folder / entry["path"]
        if not path.is_file():
            problems.append(f"{entry['path']}: missing")
        elif path.stat().st_size != entry["bytes"] or sha256_of(path) != entry["sha256"]:
            problems.append(f"{entry['path']}: size or SHA-256 differs from the manifest")
    return problems


class OutputFolder:
    """A folder written as a unit (see the module docstring); use it as a context manager.

    Args:
        folder: Destination folder (created if missing).
        owned: Glob patterns (relative to ``folder``) of files this kind of run writes; those
            present from an earlier run and not written again are removed at commit, as are the
            files of the earlier manifest. Other files in the folder are never touched.
        command: Recorded in the manifest (default ``sys.argv``).

    ``path(name)`` gives where to write a file (inside the staging folder); the files move to
    ``folder`` when the ``with`` block ends without an exception. Raises
    :class:`~wholebody_cwc.exceptions.OutputPathError` if another live process holds the lock.
    """

    def __init__(self, folder, owned: tuple[str, ...] = (), command: list[str] | None = None):
        self.folder = check_output_folder(folder)
        self.owned = tuple(owned)
        self.command = command
        self.staging: Path | None = None
        self.written: list[str] = []
        self.manifest_path = self.folder / MANIFEST_NAME
        self._lock = self.folder / LOCK_NAME
        self._locked = False

    # ---------------------------------------------------------------- lock
    def _acquire(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        for _ in range(2):
            try:
                handle = os.open(self._lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    pid = int(self._lock.read_text().strip() or 0)
                except (OSError, ValueError):
                    pid = 0
                if pid and pid != os.getpid() and _pid_alive(pid):
                    raise OutputPathError(
                        f"output folder {self.folder} is being written by another run (pid "
                        f"{pid}, lock {self._lock}); wait for it to finish or choose another "
                        "--out."
                    ) from None
                with contextlib.suppress(FileNotFoundError):
                    self._lock.unlink()  # stale: its writer is gone
                continue
            with os.fdopen(handle, "w") as stream:
                stream.write(f"{os.getpid()}\n")
            self._locked = True
            return
        raise OutputPathError(f"cannot lock {self._lock}; remove it if no run is writing there.")

    def _release(self) -> None:
        if self._locked:
            with contextlib.suppress(OSError):
                self._lock.unlink()
            self._locked = False

    # ---------------------------------------------------------------- staging
    def __enter__(self) -> OutputFolder:
        """Lock the folder, remove dead runs' staging folders, make this run's."""
        self._acquire()
        try:
            for stale in self.folder.glob(STAGING_PREFIX + "*"):
                pid = stale.name[len(STAGING_PREFIX):].split("-")[0]
                if not (pid.isdigit() and _pid_alive(int(pid)) and int(pid) != os.getpid()):
                    shutil.rmtree(stale, ignore_errors=True)
            self.staging = Path(
                tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{os.getpid()}-", dir=self.folder)
            )
        except BaseException:
            self._release()
            raise
        return self

    def path(self, name: str) -> Path:
        """Where to write the file ``name`` (relative to the folder) during the run."""
        if self.staging is None:
            raise RuntimeError("OutputFolder.path() outside its with block")
        relative = Path(name)
        if relative.is_absolute() or ".." in relative.parts:
            raise OutputPathError(f"{name!r} must be a relative path inside {self.folder}.")
        target = self.staging / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        key = relative.as_posix()
        if key not in self.written:
            self.written.append(key)
        return target

    def final(self, name: str) -> Path:
        """Where the file ``name`` is once the run is committed."""
        return self.folder / name

    def __exit__(self, kind, value, traceback) -> None:
        """Commit on success; on any exception (Ctrl-C too) drop the staged files."""
        try:
            if kind is None:
                if interrupted():  # a swallowed Ctrl-C: never commit an interrupted run
                    raise KeyboardInterrupt
                self._commit()
        finally:
            if self.staging is not None:
                shutil.rmtree(self.staging, ignore_errors=True)
                self.staging = None
            self._release()

    def _commit(self) -> None:
        # the commit is a handful of renames: an interrupt waits until it is done
        previous = signal.getsignal(signal.SIGINT)
        deferred: list[int] = []
        in_main = _in_main_thread()
        if in_main:
            signal.signal(signal.SIGINT, lambda number, frame: deferred.append(number))
        try:
            present = [name for name in self.written if (self.staging / name).is_file()]
            entries = [
                {
                    "path": name,
                    "bytes": (self.staging / name).stat().st_size,
                    "sha256": sha256_of(self.staging / name),
                }
                for name in present
            ]
            old = read_manifest(self.folder) or {}
            stale = {entry.get("path") for entry in old.get("files", []) if entry.get("path")}
            for pattern in self.owned:
                stale.update(p.relative_to(self.folder).as_posix()
                             for p in self.folder.glob(pattern) if p.is_file())
            # from here on the folder is incomplete until the new manifest is written
            with contextlib.suppress(FileNotFoundError):
                self.manifest_path.unlink()
            for name in sorted(stale - set(present)):
                target = self.folder / name
                if target.is_file() and self.folder.resolve() in target.resolve().parents:
                    target.unlink()
            for name in present:
                target = self.folder / name
                target.parent.mkdir(parents=True, exist_ok=True)
                os.replace(self.staging / name, target)
            _fsync_folder(self.folder)
            manifest = {
                "format": MANIFEST_FORMAT,
                "version": MANIFEST_VERSION,
                "complete": True,
                **provenance(self.command),
                "files": entries,
            }
            atomic_write(self.manifest_path, dumps_json(manifest) + "\n")
        finally:
            if in_main:
                signal.signal(signal.SIGINT, previous)
        if deferred:
            raise KeyboardInterrupt


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def describe_os_error(error: OSError) -> str:
    """One line for an OSError: what failed, on which path, and what to do."""
    if isinstance(error, OutputPathError):
        return str(error)
    name = error.filename
    where = f" {name}" if name else ""
    if error.errno == errno.ENOSPC:
        hint = "free some space or write elsewhere (--out); earlier files were left intact"
    elif error.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        hint = "choose a writable place (--out)"
    elif error.errno == errno.EISDIR:
        hint = "a folder is where a file was expected; choose another path"
    elif error.errno == errno.ENOTDIR:
        hint = "a file is where a folder was expected; choose another path"
    elif error.errno == errno.ENOENT:
        hint = "check the path"
    else:
        hint = "check the path and the disk"
    return f"{error.strerror or error}:{where}; {hint}."
