"""Safe file handling shared by every writer and reader: output paths checked before any work,
atomic writes (one file or several together), a lock on an output folder, pickle-free ``.npz``.

Conventions of every command (README, "Commands"): ``-o FILE`` must name a file in an existing
folder; ``--out DIR`` may name a folder that does not exist yet, which is then created. Paths are
checked before any work (``check_output_file``, ``check_output_dir``) and errors name the user's
path, never a temporary one.
"""

from __future__ import annotations

import errno
import fcntl
import io
import os
import zipfile
import zlib
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from exuchair.size_limits import FILE_BYTES

LOCK_NAME = ".exuchair.lock"  # the lock file of an output folder (git-ignored)


class FileFormatError(ValueError):
    """A missing, unreadable or malformed input file."""


class OutputPathError(ValueError):
    """An output path that cannot be written (a folder given for a file, a missing folder, ...)."""


class FolderBusyError(ValueError):
    """An output folder locked by another running command."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _writable_dir(d: Path, option: str, path: str | Path) -> None:
    if not d.is_dir():
        raise OutputPathError(f"{option} {path}: {d} is not a folder")
    if not os.access(d, os.W_OK | os.X_OK):
        raise OutputPathError(f"{option} {path}: the folder {d} is not writable")


def check_output_file(path: str | Path, option: str = "-o", suffixes: tuple[str, ...] = ()) -> Path:
    """``path`` as an output file: not a folder, in an existing writable folder, with one of
    ``suffixes`` (e.g. ``(".png",)``) if given. Raises OutputPathError naming ``option path``."""
    p = Path(path)
    if str(path) == "" or p.is_dir():
        raise OutputPathError(f"{option} {path}: is a folder; give a file name")
    if p.exists() and not p.is_file():
        raise OutputPathError(f"{option} {path}: exists and is not a regular file")
    if suffixes and p.suffix.lower() not in suffixes:
        raise OutputPathError(f"{option} {path}: the file must end in {' or '.join(suffixes)}")
    parent = p.parent
    if not parent.exists():
        raise OutputPathError(f"{option} {path}: the folder {parent} does not exist (create it first)")
    _writable_dir(parent, option, path)
    return p


def check_output_dir(path: str | Path, option: str = "--out") -> Path:
    """``path`` as an output folder: an existing writable folder, or one that can be created
    (its nearest existing ancestor is a writable folder). Raises OutputPathError."""
    p = Path(path)
    if str(path) == "":
        raise OutputPathError(f"{option}: empty folder name")
    if p.exists():
        if not p.is_dir():
            raise OutputPathError(f"{option} {path}: exists and is not a folder")
        _writable_dir(p, option, path)
        return p
    ancestor = p.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    _writable_dir(ancestor, option, path)
    return p


def check_distinct(*paths: str | Path | None) -> None:
    """Raise OutputPathError if two of the given output paths are the same file."""
    seen: dict[Path, str] = {}
    for p in paths:
        if p is None:
            continue
        key = Path(os.path.abspath(p))
        if key in seen:
            raise OutputPathError(f"{p}: the same path is given for two outputs")
        seen[key] = str(p)


def _temp_for(path: Path, data: bytes) -> str:
    """Write ``data`` to a new temporary file beside ``path``; returns its name."""
    import tempfile  # here: 5 ms of start-up (random, shutil, bz2, lzma) for commands that only read

    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp creates 0600; give the usual file mode
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return tmp


def atomic_write_many(files: Mapping[str | Path, bytes]) -> None:
    """Write several files so that either all are replaced or none: every new file is written
    beside its target first, then all are moved into place. The folders must exist; errors
    (OutputPathError) name the user's path."""
    temps: list[tuple[str, Path]] = []
    try:
        for target, data in files.items():
            path = Path(target)
            if not path.parent.is_dir():
                raise OutputPathError(f"cannot write {path}: the folder {path.parent} does not exist")
            try:
                temps.append((_temp_for(path, data), path))
            except OSError as exc:
                raise OutputPathError(f"cannot write {path}: {exc.strerror or exc}") from None
        for tmp, path in temps:
            try:
                os.replace(tmp, path)
            except OSError as exc:
                why = "is a folder" if exc.errno in (errno.EISDIR, errno.ENOTEMPTY, errno.EEXIST) \
                    else (exc.strerror or str(exc))
                raise OutputPathError(f"cannot write {path}: {why}") from None
    finally:
        for tmp, _ in temps:
            Path(tmp).unlink(missing_ok=True)  # moved files are gone already


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see either the old or the complete new file.
    The folder must exist (a missing folder is an error, never created silently)."""
    atomic_write_many({path: data})


def atomic_write_text(path: str | Path, text: str) -> None:
    """Atomic text write (UTF-8)."""
    atomic_write_bytes(path, text.encode())


def figure_png(fig, **savefig_kwargs) -> bytes:
    """A matplotlib figure rendered to PNG bytes in memory; the figure is closed."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", **savefig_kwargs)
    plt.close(fig)
    return buf.getvalue()


def save_figure(fig, path: str | Path, **savefig_kwargs) -> None:
    """Render a matplotlib figure to PNG in memory, write it atomically, and close the figure."""
    atomic_write_bytes(path, figure_png(fig, **savefig_kwargs))


def npz_bytes(arrays: dict[str, Any]) -> bytes:
    """A compressed ``.npz`` in memory; strings are stored as unicode arrays (no pickle)."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return buf.getvalue()


def save_npz(path: str | Path, arrays: dict[str, Any]) -> None:
    """Write a compressed ``.npz`` atomically; strings are stored as unicode arrays (no pickle)."""
    atomic_write_bytes(path, npz_bytes(arrays))


def load_npz(path: str | Path, what: str = "file") -> dict[str, np.ndarray]:
    """Read every array of an ``.npz`` with ``allow_pickle=False``; errors become FileFormatError.
    Archives whose arrays would need more memory than this machine allows are refused unread."""
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(f"{what} {path}: no such file")
    if not zipfile.is_zipfile(path):  # also rejects .npy and pickles before numpy looks at them
        raise FileFormatError(f"{what} {path}: not a .npz archive (no zip structure)")
    try:
        with zipfile.ZipFile(path) as z:
            size = sum(info.file_size for info in z.infolist())
        limit = FILE_BYTES.bound()
        if size > limit:
            raise FileFormatError(f"{what} {path}: its arrays take {size / 1024**2:.0f} MiB, more than "
                                  f"the {limit / 1024**2:.0f} MiB this machine reads from one file")
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError, zlib.error) as exc:
        if isinstance(exc, FileFormatError):
            raise
        raise FileFormatError(f"{what} {path}: not a readable .npz ({exc})") from exc


def npz_text(arrays: dict[str, np.ndarray], key: str, what: str = "file") -> str:
    """The text entry ``key`` (a 0-d array) of arrays read by :func:`load_npz`; FileFormatError
    if it is missing or not a scalar."""
    if key not in arrays or np.ndim(arrays[key]) != 0:
        raise FileFormatError(f"{what} lacks the text entry {key!r}")
    return str(arrays[key][()])


@contextmanager
def folder_lock(folder: str | Path, option: str = "--out") -> Iterator[Path]:
    """Hold an exclusive lock on an output folder (created if missing) while the block runs.

    A second command on the same folder gets FolderBusyError at once, naming the process that
    holds it. The lock is the operating system's (flock), so it ends with its process, even a
    killed one; the small lock file stays (LOCK_NAME)."""
    folder = Path(folder)
    check_output_dir(folder, option)
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            raise FolderBusyError(f"{option} {folder}: in use by another run (process {holder}); wait for "
                                  "it to finish or choose another folder") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield folder
    finally:
        os.close(fd)  # releases the lock
