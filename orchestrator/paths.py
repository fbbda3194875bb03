"""Output locations checked before anything runs: a folder or file that cannot be written is refused up front.

Every command that writes (a sweep's or tuning's results folder, ``run --out FILE.csv``, the
report, the exports, the design folder) checks its target here first, so that a bad location
costs a message, not a computed result. The checks write nothing; they look for the first
folder on the way that exists, and ask the operating system whether this process may create
entries in it and on which file system it lies. Both checks share :func:`output_path` (the empty
string, a dangling symbolic link) and :func:`_writable` (mode bits, a read-only or virtual
file system). :func:`check_distinct` refuses an output that is one of the command's inputs.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from .errors import ConfigError

__all__ = ["VIRTUAL_FILE_SYSTEMS", "output_path", "check_folder_target", "check_file_target", "check_distinct"]

VIRTUAL_FILE_SYSTEMS = frozenset({
    "proc", "sysfs", "devtmpfs", "devpts", "cgroup", "cgroup2", "debugfs", "tracefs", "securityfs", "pstore", "bpf",
    "configfs", "fusectl", "mqueue", "efivarfs", "binfmt_misc", "nsfs", "rpc_pipefs", "autofs", "hugetlbfs",
})
"""File systems of the kernel's own (Linux /proc/self/mounts types): no file of ours belongs there, even for root."""


def output_path(path: str | os.PathLike[str], what: str) -> Path:
    """``path`` as a Path, refusing the empty string (Path("") is the current folder) and a dangling link.

    Raises:
        ConfigError: naming ``what``.
    """
    if os.fspath(path) == "":
        raise ConfigError(f"{what}: received an empty path; expected a file or folder name")
    path = Path(path)
    for link in (path, *path.parents):
        if link.is_symlink() and not link.exists():
            target = os.readlink(link)
            raise ConfigError(f"{what} {path}: {link} is a symbolic link to {target}, which does not exist; expected "
                              f"an existing target or no link (remove the link or give another location)")
    return path


def _mounted_type(folder: Path) -> str | None:
    """The type of the file system that holds ``folder`` (an existing folder), or None where it is not known."""
    try:
        mounts = Path("/proc/self/mounts").read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:  # not Linux, or no procfs: the mode bits are all there is to ask
        return None
    where, best, kind = os.path.realpath(folder), "", None
    for line in mounts:
        fields = line.split()
        if len(fields) < 3:
            continue
        point = fields[1].encode().decode("unicode_escape")  # mount points escape blanks as \040
        if (where == point or where.startswith(point.rstrip("/") + "/")) and len(point) >= len(best):
            best, kind = point, fields[2]
    return kind


def _existing_ancestor(path: Path, what: str, elsewhere: str) -> Path:
    """The nearest existing folder on the way to ``path`` (``path`` itself excluded)."""
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(f"{what} {path} cannot be created: {parent} is a file, not a folder; expected a "
                                  f"folder there ({elsewhere})")
            return parent
    raise ConfigError(f"{what} {path}: no existing folder on its path")  # unreachable: / exists


def _writable(folder: Path, what: str, path: Path, elsewhere: str) -> None:
    kind = _mounted_type(folder)
    if kind in VIRTUAL_FILE_SYSTEMS:
        raise ConfigError(f"{what} {path} cannot be written: {folder} is on the kernel's virtual file system {kind}; "
                          f"expected a folder on a disk ({elsewhere})")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ConfigError(f"{what} {path} cannot be written: {folder} is read-only for this user; expected a "
                          f"writable folder ({elsewhere}, or make it writable)")


def _same(a: Path, b: Path) -> bool:
    """Whether two paths name one file: the same resolved path, or the same inode (a hard link, a bind mount)."""
    if a.resolve() == b.resolve():
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet): no inode to share
        return False


def check_distinct(outputs: Iterable[str | os.PathLike[str]], inputs: Iterable[str | os.PathLike[str]],
                   what: str) -> None:
    """Refuse an output that is one of the command's inputs (it would be overwritten while, or before, it is read).

    Args:
        outputs: every file the command writes.
        inputs: every file it reads (its system or description, the components' FMUs, ...).
        what: the output option, for the message (``"--out"``).

    Raises:
        ConfigError: naming the output and the input it would overwrite.
    """
    inputs = [Path(i) for i in inputs]
    for output in map(Path, outputs):
        for given in inputs:
            if _same(output, given):
                raise ConfigError(f"{what} {output} would overwrite the input {given}; expected an output apart from "
                                  f"the command's inputs (give another location)")


def check_folder_target(folder: str | os.PathLike[str], what: str, elsewhere: str = "give another location") -> None:
    """Refuse a folder that cannot be created or written into.

    Args:
        folder: the folder (it may not exist yet: it is then created with its parents).
        what: what it is, for the messages (``"results folder"``).
        elsewhere: how to give another location, for the messages (``"give --out DIR"``).

    Raises:
        ConfigError: ``folder`` is empty, a dangling link, or it or a folder on its path is a
            file, or the folder that would receive the new entries is read-only or virtual.
    """
    folder = output_path(folder, what)
    if folder.exists():
        if not folder.is_dir():
            raise ConfigError(f"{what} {folder} is a file; expected a folder (remove the file or {elsewhere})")
        _writable(folder, what, folder, elsewhere)
        return
    _writable(_existing_ancestor(folder, what, elsewhere), what, folder, elsewhere)


def check_file_target(path: str | os.PathLike[str], what: str, example: str) -> None:
    """Refuse a file that cannot be written: a folder in its place, a missing or read-only folder.

    Args:
        path: the file to write (replaced if it exists).
        what: what it is, for the messages (``"--out"``).
        example: a file name to suggest when ``path`` is a folder (``"result.csv"``).

    Raises:
        ConfigError: ``path`` is empty, a dangling link or a folder, its folder does not exist
            or is a file, or its folder is read-only or virtual.
    """
    path = output_path(path, what)
    if path.is_dir():
        raise ConfigError(f"{what} {path} is a folder; expected a file name, e.g. {path / example}")
    parent = path.absolute().parent
    if not parent.exists():
        _existing_ancestor(path, what, "give another location")  # names a file in the way, if that is the cause
        raise ConfigError(f"{what} {path}: the folder {parent} does not exist; expected an existing folder "
                          f"(create it first)")
    if not parent.is_dir():
        raise ConfigError(f"{what} {path} cannot be created: {parent} is a file, not a folder; expected a folder "
                          f"there (give another location)")
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigError(f"{what} {path} cannot be written: the file is read-only for this user; expected a "
                          f"writable file (give another location, or make it writable)")
    _writable(parent, what, path, "give another location")
