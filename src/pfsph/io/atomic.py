"""Atomic file writing.

Every writer here first writes into a temporary file that lives in the *same directory*
as the target (so the final rename never crosses a file-system boundary), named
``.<target name>.<random>.tmp``.  The data are flushed and ``fsync``-ed, then the
temporary file is moved onto the target with :func:`os.replace`, which is atomic on
POSIX and Windows.  If anything raises before the rename, the temporary file is deleted
and an already existing target file is left untouched.

A reader therefore sees either the complete old file or the complete new file, never a
truncated one -- important for checkpoints and snapshots of long simulations that may
be killed at any moment.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from typing import IO

import numpy as np

__all__ = [
    "atomic_open",
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_save_npz",
]

#: Modes accepted by :func:`atomic_open` (write-only, truncating; no append/read).
_ALLOWED_MODES = {"w", "wt", "wb"}

#: Keyword names that :func:`numpy.savez` reserves for itself.
_NPZ_RESERVED_NAMES = {"file", "allow_pickle"}


def _default_file_permissions() -> int:
    """Permission bits a freshly created regular file would get (0o666 minus umask).

    :func:`tempfile.mkstemp` creates files with mode 0o600; without correcting this the
    final file would be unreadable for other users, unlike a file written with ``open``.
    """
    current_umask = os.umask(0o022)  # reading the umask requires setting it ...
    os.umask(current_umask)  # ... and immediately restoring it
    return 0o666 & ~current_umask


def _fsync_directory(directory: str) -> None:
    """Best-effort ``fsync`` of a directory so the rename itself is durable."""
    try:
        directory_fd = os.open(directory, os.O_RDONLY)
    except OSError:  # e.g. Windows, where directories cannot be opened
        return
    try:
        os.fsync(directory_fd)
    except OSError:
        pass
    finally:
        os.close(directory_fd)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "wb") -> Iterator[IO]:
    """Open a temporary file that atomically replaces ``path`` when the block exits.

    Parameters
    ----------
    path:
        Final destination of the file.  Its directory must exist.
    mode:
        ``"wb"`` (default, binary) or ``"w"``/``"wt"`` (text, UTF-8).

    Yields
    ------
    file object
        Writable file object of the temporary file.

    On normal exit the file is flushed, ``fsync``-ed, closed and moved onto ``path`` with
    :func:`os.replace`.  If the block raises, the temporary file is removed, ``path`` is
    left unchanged and the exception propagates.
    """
    if mode not in _ALLOWED_MODES:
        raise ValueError(f"atomic_open supports modes {sorted(_ALLOWED_MODES)}, got {mode!r}")
    target_path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(target_path))
    base_name = os.path.basename(target_path)
    if not base_name:
        raise ValueError(f"atomic_open needs a file path, got directory-like {target_path!r}")

    file_descriptor, temporary_path = tempfile.mkstemp(
        prefix=f".{base_name}.", suffix=".tmp", dir=directory
    )
    try:
        # Keep the permissions of an existing target, otherwise use the umask default.
        try:
            permissions = os.stat(target_path).st_mode & 0o7777
        except FileNotFoundError:
            permissions = _default_file_permissions()
        if hasattr(os, "fchmod"):
            os.fchmod(file_descriptor, permissions)

        if "b" in mode:
            file_object = os.fdopen(file_descriptor, "wb")
        else:
            file_object = os.fdopen(file_descriptor, "w", encoding="utf-8")
        file_descriptor = -1  # now owned by file_object
        with file_object:
            yield file_object
            file_object.flush()
            os.fsync(file_object.fileno())
        os.replace(temporary_path, target_path)
    except BaseException:
        if file_descriptor >= 0:
            os.close(file_descriptor)
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary_path)
        raise
    _fsync_directory(directory)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Atomically write the bytes ``data`` to ``path`` (see :func:`atomic_open`)."""
    with atomic_open(path, "wb") as file_object:
        file_object.write(data)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Atomically write the string ``text`` (UTF-8 encoded) to ``path``."""
    with atomic_open(path, "w") as file_object:
        file_object.write(text)


def atomic_save_npz(path: str | os.PathLike, /, **arrays: np.ndarray) -> None:
    """Atomically save named arrays into an uncompressed ``.npz`` archive at ``path``.

    Unlike :func:`numpy.savez` called with a file name, no ``.npz`` suffix is ever
    appended: the archive is written exactly at ``path``, which must therefore already
    end with ``.npz``.  The names ``file`` and ``allow_pickle`` are reserved by NumPy and
    rejected.
    """
    target_path = os.fspath(path)
    if not target_path.endswith(".npz"):
        raise ValueError(f"atomic_save_npz: path must end with '.npz', got {target_path!r}")
    reserved = _NPZ_RESERVED_NAMES.intersection(arrays)
    if reserved:
        raise ValueError(f"atomic_save_npz: array names {sorted(reserved)} are reserved by numpy")
    with atomic_open(target_path, "wb") as file_object:
        np.savez(file_object, **arrays)
