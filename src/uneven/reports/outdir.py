"""Output paths that never lose a user's file: the manifest, the replacement rule, atomic writes.

The rule: ``uneven`` never deletes or overwrites anything it did not write
itself, unless asked with ``--overwrite``; even then it refuses a directory
that holds a file no ``uneven`` command wrote.

- Every output directory gets :data:`MANIFEST` (``uneven-manifest.json``),
  listing each file ``uneven`` wrote there with its size [bytes] and SHA-256
  (files that grow while a sweep runs are listed without a hash).
- An existing ``--out`` directory is used only if it is empty, or with
  ``--overwrite`` if every file in it is listed in its manifest (and, where
  a hash is listed, still has that content). A directory locked by a running
  sweep is never replaced.
- A directory output is written into a hidden temporary directory beside it
  (``.NAME.tmp-PID-*``) and renamed into place when complete; a failure (also
  Ctrl-C, SIGTERM, a full disk) removes the temporary directory and leaves
  the old output as it was. Temporary directories of a process that died
  (``kill -9``) are removed by the next ``uneven`` command writing there.
- A single output file (``export-mjcf``) is written to a temporary file and
  renamed, so a failure leaves no partial or empty file.

File-system failures become :class:`~uneven.core.errors.FileSystemError` (one line,
path and the operating system's reason); refusals
:class:`~uneven.core.errors.OutputExistsError`.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterator
from importlib import metadata
from pathlib import Path
from typing import Any

from uneven.core.errors import FileSystemError, InputError, OutputExistsError
from uneven.core.files import check_not_root, check_output_kind, file_type, read_input
from uneven.core.interrupts import deferred

#: name of the manifest in every output directory
MANIFEST = "uneven-manifest.json"
MANIFEST_FORMAT = "uneven-manifest/1"
#: lock file of a sweep directory, held (``fcntl.flock``) by the process writing it
LOCK = "sweep.lock"
#: in a temporary output directory while it is written: proves a stale one is uneven's (removed before the manifest)
INCOMPLETE = ".uneven-incomplete"
#: how many file names a refusal lists
SHOWN = 5


def _version() -> str:
    try:
        return metadata.version("uneven")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _walk(directory: Path) -> tuple[list[str], list[str]]:
    """Regular files under ``directory`` (sorted POSIX paths relative to it), and every other entry, described.

    Symbolic links (to anything), empty directories, FIFOs, devices and sockets
    are "other": no ``uneven`` command writes them, so none is ever replaced.
    Links are not followed.
    """
    files, other = [], []
    for root, dirs, names in os.walk(directory, followlinks=False):
        base = Path(root)
        for d in list(dirs):
            p = base / d
            rel = p.relative_to(directory).as_posix()
            if p.is_symlink():
                dirs.remove(d)
                other.append(f"{rel} (a symbolic link)")
            elif not any(p.iterdir()):
                other.append(f"{rel}/ (an empty directory)")
        for name in names:
            p = base / name
            rel = p.relative_to(directory).as_posix()
            mode = os.lstat(p).st_mode
            if stat.S_ISLNK(mode):
                other.append(f"{rel} (a symbolic link)")
            elif stat.S_ISREG(mode):
                files.append(rel)
            else:
                other.append(f"{rel} ({file_type(mode)})")
    return sorted(files), sorted(other)


#: a temporary name ``uneven`` makes: ``.NAME.tmp-PID-`` and the eight random characters of :func:`tempfile.mkstemp`
_TEMP = re.compile(r"^(?P<dir>.*/)?\.(?P<name>[^/]+)\.tmp-(?P<pid>[0-9]+)-[a-z0-9_]{8}$")


def temp_path(path: Path) -> Path:
    """A new temporary file beside ``path`` (``.NAME.tmp-PID-XXXXXXXX``, created empty, the user's umask)."""
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.tmp-{os.getpid()}-", dir=path.parent)
    os.close(fd)
    os.chmod(name, 0o666 & ~_umask())
    return Path(name)


def is_stale_temp(path: Path, name: str | None = None) -> bool:
    """Whether ``path`` is a temporary file ``uneven`` made (of ``name``, if given) whose process is gone.

    Proof: the exact temporary-name form with its random part, a process id that
    is not running, and a regular file (not a link, not a directory).
    """
    m = _TEMP.match(path.name)
    if m is None or (name is not None and m["name"] != name):
        return False
    pid = int(m["pid"])
    if pid == os.getpid() or _alive(pid):
        return False
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def write_manifest(directory: Path, command: str, growing: tuple[str, ...] = ()) -> None:
    """Write :data:`MANIFEST` listing every file now in ``directory``, plus ``growing`` names (no hash).

    Args:
        directory: the output directory (or its temporary twin).
        command: the ``uneven`` subcommand writing it, e.g. ``run``.
        growing: files that change after the manifest is written (a sweep's table and journal).
    """
    files: dict[str, Any] = {}
    for name in _walk(directory)[0]:
        if name != MANIFEST and name not in growing:
            files[name] = {"bytes": (directory / name).stat().st_size, "sha256": _sha256(directory / name)}
    for name in growing:
        files[name] = {"bytes": None, "sha256": None}
    data = {
        "format": MANIFEST_FORMAT,
        "written_by": f"uneven {_version()}",
        "command": command,
        "rule": "uneven replaces this directory only with --overwrite, and only if every file in it is listed here",
        "files": dict(sorted(files.items())),
    }
    with open(directory / MANIFEST, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2)
        f.write("\n")


def _read_manifest(directory: Path) -> dict[str, Any] | None:
    """The directory's manifest, or None: missing, not a bounded regular file (a FIFO never hangs), not JSON."""
    try:
        data = json.loads(read_input(directory / MANIFEST, "manifest"))
    except (InputError, ValueError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT or not isinstance(data.get("files"), dict):
        return None
    return data


def has_manifest(directory: Path) -> bool:
    """True if ``directory`` is an ``uneven`` output directory (it has a readable manifest)."""
    return _read_manifest(Path(directory)) is not None


def written_by_uneven(path: Path) -> bool:
    """True if ``path`` is listed in its directory's manifest and still has the content listed there."""
    path = Path(path)
    manifest = _read_manifest(path.parent)
    entry = manifest["files"].get(path.name) if manifest else None
    if not isinstance(entry, dict) or not path.is_file():
        return False
    return entry.get("sha256") is None or _sha256(path) == entry["sha256"]


def record_in_manifest(path: Path) -> None:
    """Add a file ``uneven`` just wrote to its directory's manifest (if the directory has one).

    So a file added to an output directory later (``uneven animate`` into a run
    directory) does not make ``--overwrite`` refuse that directory.
    """
    path = Path(path)
    manifest = _read_manifest(path.parent)
    if manifest is None:
        return
    manifest["files"][path.name] = {"bytes": path.stat().st_size, "sha256": _sha256(path)}
    manifest["files"] = dict(sorted(manifest["files"].items()))
    tmp = temp_path(path.parent / MANIFEST)
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(manifest, f, indent=2)
            f.write("\n")
        os.replace(tmp, path.parent / MANIFEST)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def foreign_files(directory: Path) -> list[str]:
    """Files in ``directory`` that no ``uneven`` command wrote (or that changed since), sorted.

    A file counts as written by ``uneven`` if it is a regular file the directory's
    manifest lists (with the same SHA-256, where one is listed), or a temporary
    twin of a listed file left by an ``uneven`` process that is gone
    (:func:`is_stale_temp`). Links, empty directories and special files never do.
    """
    manifest = _read_manifest(directory)
    listed: dict[str, Any] = manifest["files"] if manifest else {}
    files, other = _walk(directory)
    foreign = list(other)
    for name in files:
        if manifest is not None and name == MANIFEST:
            continue
        temp = _TEMP.match(name)
        if temp and f"{temp['dir'] or ''}{temp['name']}" in listed and is_stale_temp(directory / name):
            continue
        entry = listed.get(name)
        if not isinstance(entry, dict):
            foreign.append(name)
        elif entry.get("sha256") and _sha256(directory / name) != entry["sha256"]:
            foreign.append(f"{name} (changed since uneven wrote it)")
    return sorted(foreign)


def _listing(names: list[str]) -> str:
    shown = ", ".join(names[:SHOWN])
    return shown + (f" and {len(names) - SHOWN} more" if len(names) > SHOWN else "")


def sweep_locked(directory: Path) -> int | None:
    """The process id holding ``directory``'s sweep lock, or ``None`` if no process holds it."""
    path = directory / LOCK
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO named like the lock does not hang
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            text = os.pread(fd, 32, 0).decode(errors="replace").strip()
            return int(text) if text.isdigit() else -1
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def check_target(target: Path, overwrite: bool, flag: str = "--out") -> None:
    """Refuse an output directory ``uneven`` may not write, before any work starts.

    Args:
        target: the output directory.
        overwrite: the user passed ``--overwrite``.
        flag: the option naming ``target``, for messages.

    Raises:
        OutputExistsError: ``target`` is a file, holds files without ``--overwrite``,
            holds files no ``uneven`` command wrote, or is locked by a running sweep.
        FileSystemError: a parent of ``target`` is not a directory.
    """
    target = Path(target)
    check_not_root(target, flag)
    _check_parent(target)
    check_output_kind(target, flag)
    if not target.exists() and not target.is_symlink():
        return
    if target.is_symlink():
        raise OutputExistsError(
            f"{flag} {target}",
            "this is a symbolic link (replacing it would replace the link, not what it points to)",
            "give the directory itself (nothing was written)",
        )
    if not target.is_dir():
        raise OutputExistsError(
            f"{flag} {target}", "this is a file, not a directory", "give a directory path (nothing was written)"
        )
    files, other = _walk(target)
    files += other
    if not files:
        return
    pid = sweep_locked(target)
    if pid is not None:
        raise OutputExistsError(
            f"{flag} {target}",
            f"a sweep (process {pid}) is writing this directory now",
            "wait for it to finish or stop it; nothing was written",
        )
    if not overwrite:
        hint = " or --resume to complete the sweep in it" if (target / "sweep.json").exists() else ""
        raise OutputExistsError(
            f"{flag} {target}",
            f"the directory is not empty ({len(files)} files: {_listing(files)})",
            f"give a new or empty directory, or add --overwrite to replace an earlier uneven output{hint}",
        )
    foreign = foreign_files(target)
    if foreign:
        raise OutputExistsError(
            f"{flag} {target}",
            f"holds {len(foreign)} files no uneven command wrote ({_listing(foreign)})",
            f"--overwrite replaces only files listed in {MANIFEST}; move them away or choose another directory",
        )


def _check_parent(target: Path) -> None:
    """The nearest existing ancestor of ``target`` must be a directory."""
    for parent in Path(os.path.abspath(target)).parents:
        if parent.exists():
            if not parent.is_dir():
                raise FileSystemError(str(target), "create", f"{parent} is a file, not a directory")
            return


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale(parent: Path, name: str) -> None:
    """Remove temporary twins of ``parent/name`` left by ``uneven`` processes that died (``kill -9``).

    A ``.NAME.old-PID-*`` directory (the previous output, moved aside just
    before the new one was renamed into place) is renamed back if ``NAME`` is
    missing, so a kill at that instant loses nothing.
    """
    pattern = re.compile(rf"^\.{re.escape(name)}\.(tmp|old)-(\d+)-[a-z0-9_]{{8}}$")
    try:
        entries = list(parent.iterdir())
    except OSError:
        return
    for entry in entries:
        m = pattern.match(entry.name)
        if not m or int(m[2]) == os.getpid() or _alive(int(m[2])) or entry.is_symlink():
            continue
        with contextlib.suppress(OSError):
            if m[1] == "old" and not (parent / name).exists():
                os.rename(entry, parent / name)
            elif entry.is_dir():
                if (entry / INCOMPLETE).is_file() or has_manifest(entry):  # only what uneven provably wrote
                    shutil.rmtree(entry)
            elif m[1] == "tmp":
                entry.unlink()


@contextlib.contextmanager
def atomic_directory(target: Path, *, overwrite: bool = False, command: str = "run") -> Iterator[Path]:
    """Yield a temporary directory that replaces ``target`` only if the block succeeds.

    Args:
        target: the output directory (see the module docstring for when it may be replaced).
        overwrite: the user passed ``--overwrite``.
        command: the subcommand writing, recorded in the manifest.

    Raises:
        OutputExistsError: ``target`` may not be replaced (checked before and after the block).
        FileSystemError: the file system refused a write, a rename or a directory.
    """
    target = Path(target)
    check_target(target, overwrite)
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        clean_stale(parent, target.name)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-{os.getpid()}-", dir=parent))
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it private; the output is an ordinary directory
        (tmp / INCOMPLETE).write_text(f"uneven {command}, process {os.getpid()}\n", encoding="utf-8")
    except OSError as exc:
        raise _fs_error(exc, "create the output directory", target) from None
    try:
        try:
            yield tmp
            (tmp / INCOMPLETE).unlink()
            write_manifest(tmp, command)
        except OSError as exc:
            raise _fs_error(exc, "write", target, tmp) from None
        check_target(target, overwrite)  # files may have appeared while the run ran
        with deferred():  # Ctrl-C or SIGTERM between the two renames would leave no output in place
            _replace(tmp, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _fs_error(exc: OSError, action: str, target: Path, tmp: Path | None = None) -> FileSystemError:
    """A :class:`FileSystemError` naming the user's path: ``tmp/x`` becomes ``target/x``."""
    name = exc.filename
    if name is not None and tmp is not None:
        try:
            name = str(target / Path(os.fsdecode(name)).relative_to(tmp))
        except ValueError:
            name = str(target)
    elif name is not None and Path(os.fsdecode(name)).name.startswith(f".{target.name}."):
        name = str(target)  # a temporary twin: the user knows the target
    return FileSystemError(str(name if name is not None else target), action, exc.strerror or str(exc))


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _replace(tmp: Path, target: Path) -> None:
    """Rename ``tmp`` to ``target``; an existing ``target`` is moved aside first and restored on failure."""
    old = None
    try:
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-{os.getpid()}-", dir=target.parent))
            os.rmdir(old)
            os.rename(target, old)
        os.rename(tmp, target)
    except OSError as exc:
        if old is not None and not target.exists():
            with contextlib.suppress(OSError):
                os.rename(old, target)
        raise _fs_error(exc, "move the finished output into place at", target) from None
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def check_file_target(path: Path, overwrite: bool, written: Callable[[Path], bool], flag: str = "FILE") -> None:
    """Refuse to replace ``path`` unless ``overwrite`` and ``written(path)`` proves ``uneven`` wrote it, unchanged.

    Args:
        path: the output file.
        overwrite: the user passed ``--overwrite``.
        written: whether an existing file is ``uneven``'s and unchanged (e.g. a content hash it carries).
        flag: the argument naming ``path``, for messages.

    Raises:
        OutputExistsError: ``path`` is a directory, a link (also a dangling one), a FIFO or a device,
            or exists and may not be replaced.
        FileSystemError: a parent of ``path`` is not a directory.
    """
    path = Path(path)
    _check_parent(path)
    check_output_kind(path, flag)
    if path.is_symlink():
        raise OutputExistsError(
            f"{flag} {path}", "this is a symbolic link", "give the path of a regular file (nothing was written)"
        )
    if not path.exists():
        return
    if path.is_dir():
        raise OutputExistsError(f"{flag} {path}", "this is a directory", "give a file path (nothing was written)")
    if not overwrite:
        raise OutputExistsError(
            f"{flag} {path}",
            "the file exists",
            "choose another file, or add --overwrite to replace a file uneven wrote",
        )
    if not written(path):
        raise OutputExistsError(
            f"{flag} {path}",
            "the file exists and was not written by uneven, or was edited since",
            "--overwrite replaces only files uneven wrote and nobody changed; choose another file",
        )


def write_file_atomic(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path`` and rename it into place.

    Raises:
        FileSystemError: the file system refused; no partial or empty ``path`` is left.
    """
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        clean_stale(path.parent, path.name)
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.tmp-{os.getpid()}-", dir=path.parent)
        tmp = Path(name)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o666 & ~_umask())
        with deferred():
            os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise _fs_error(exc, "write", path) from None
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                tmp.unlink()
