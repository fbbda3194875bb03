"""Writing a file so that a kill leaves the old one or the new one, never half of one (:func:`atomic_write`)."""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Callable
from pathlib import Path

from ..errors import OutputError

__all__ = ["TEMP", "atomic_write"]

TEMP = ".tmp-"
"""What the temporary names of files being written contain: ``.<name>.tmp-<pid>-<thread>``."""


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Write ``path`` through ``write(temporary_path)``, flush it to disk, then rename it into place.

    Raises:
        OutputError: the file could not be written (the old one, if any, is left as it was).
    """
    tmp = path.with_name(f".{path.name}{TEMP}{os.getpid()}-{threading.get_ident()}")
    try:
        try:
            open(tmp, "wb").close()  # Python's own error names the cause plainly, where pyarrow's wraps it
            write(tmp)
            with open(tmp, "rb+") as handle:
                os.fsync(handle.fileno())
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):  # in a folder turned read-only even this can fail
                tmp.unlink(missing_ok=True)
            raise
        _fsync_dir(path.parent)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
