"""Loading a system whatever its format: a TOML file, an SSP archive or a built-in name.

This module sits above the formats (:mod:`.toml`, :mod:`.ssp`) and dispatches on the
source, so no format needs another.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..tables import read_text
from .builtin import builtin_file
from .model import System
from .ssp import read_ssp
from .toml import load_text, system_from_table

__all__ = ["load_system"]


def load_system(source: str | os.PathLike[str] | Mapping[str, Any], settings: Mapping[str, Any] | None = None,
                base_dir: Path | None = None) -> System:
    """Load a system from a TOML file, an SSP archive, a built-in system name or a parsed table; check it
    against its FMUs. Each file is read once.

    Args:
        source: a path to a ``.toml`` file or an ``.ssp`` archive
            (:func:`orchestrator.system.ssp.read_ssp`), the name of a built-in system
            (see :func:`orchestrator.system.builtin.builtin_systems`), or a table with the keys
            of a system file (a sweep file's ``[system]``).
        settings: master settings that complete or override the file's [simulation] table.
        base_dir: what a relative ``.toml`` path and a table's relative FMU paths are relative to
            (default: the current directory).

    Raises:
        SettingsError: the system is valid with its own settings, and ``settings`` make it invalid.
        ConfigError: anything else wrong in the file, the names, or the FMUs.
    """
    if isinstance(source, Mapping):
        return system_from_table(source, base_dir or Path(), "system", settings)
    text_source = os.fspath(source)
    if text_source.endswith(".ssp"):
        return read_ssp(text_source, settings)
    is_path = isinstance(source, os.PathLike) or "/" in text_source or os.sep in text_source \
        or text_source.endswith(".toml")
    if is_path:
        path = Path(text_source) if base_dir is None else base_dir / text_source
        return load_text(read_text(path, "system file"), path, path.parent, path.stem, settings)
    with builtin_file(text_source) as path:
        return load_text(path.read_text(encoding="utf-8"), path, path.parent, text_source, settings)
