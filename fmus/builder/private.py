"""Private code: every FMU carries its Python under names of its own (see :mod:`fmus.build`).

The build key names the script module and the namespace package (:func:`private_names`);
every absolute import of our packages and of pythonfmu in a carried file is moved under that
namespace (:func:`private_imports`); the script gets :data:`PREAMBLE` as its first import
(:func:`with_preamble`); and pythonfmu's builder imports the staged script in this process
without leaving those names behind (:func:`import_state_restored`).
"""

from __future__ import annotations

import ast
import contextlib
import io
import sys
import tokenize
from pathlib import Path
from typing import Any, Callable, Iterator

__all__ = ["PACKAGES", "PRIVATE", "PREAMBLE", "TAG_LENGTH", "private_names", "private_imports",
           "import_state_restored", "with_preamble"]

PACKAGES = ("controllers", "fmus")
"""Our packages, which travel inside every FMU."""
PRIVATE = frozenset({*PACKAGES, "pythonfmu", "pythonfmu3"})
"""Top-level packages whose imports are made private in every carried file, whichever of the
last two the FMU carries: an FMU that imported the other one would fail loudly rather than use
the host's."""
PREAMBLE = "from fmus import embedding  # noqa: F401  added by fmus.build: runs first (fmus/embedding.py)\n"
"""The first import of every FMU's script (:mod:`fmus.embedding`)."""
TAG_LENGTH = 16  # hex digits of the build key in module names: 64 bits


def private_names(script_stem: str, key: str) -> tuple[str, str]:
    """(module of the FMU's script, its private namespace package) for the build ``key``.

    Every FMU carries its Python as ``<namespace>.controllers``, ``<namespace>.fmus`` and
    ``<namespace>.pythonfmu`` (3.0: ``pythonfmu3``) next to the script module: both names hold
    the build key, so no two builds share a module in one process, and none uses the host's.
    """
    tag = key[:TAG_LENGTH]
    return f"{script_stem}_{tag}", f"_nstsmc_{tag}"


def _char_columns(lines: list[str]) -> Callable[[int, int], int]:
    """Map ast's (line, UTF-8 byte column) to the column in characters."""
    def column(line: int, byte_column: int) -> int:
        return len(lines[line - 1].encode("utf-8")[:byte_column].decode("utf-8"))
    return column


def private_imports(source: str, namespace: str, origin: str = "<source>") -> str:
    """``source`` with every absolute import of our packages and pythonfmu moved under ``namespace``.

    ``from fmus.x import y`` becomes ``from <namespace>.fmus.x import y``; ``import fmus.x as m``
    ``import <namespace>.fmus.x as m``; ``import fmus`` ``import <namespace>.fmus as fmus``;
    ``import fmus.x`` ``import <namespace>.fmus.x; from <namespace> import fmus``, so every name
    keeps its meaning. Imports are found with ast and the module names located with tokenize,
    so strings, comments and other names that merely start alike are never touched, and every
    line keeps its number (tracebacks point where the sources do). Relative imports stay.

    Args:
        source: Python source.
        namespace: the private package, e.g. ``_nstsmc_0123456789abcdef``.
        origin: the file's name, for syntax errors.
    """
    tree = ast.parse(source, origin)
    lines = source.splitlines(keepends=True)
    column = _char_columns(lines)
    tokens = list(tokenize.generate_tokens(io.StringIO(source).readline))
    after_from = {
        tok.start: next(t for t in tokens[i + 1:] if t.type == tokenize.NAME).start
        for i, tok in enumerate(tokens) if tok.type == tokenize.NAME and tok.string == "from"
    }
    edits: list[tuple[tuple[int, int], tuple[int, int], str]] = []  # (start, end, text), (line, column)

    def private(name: str | None) -> bool:
        return name is not None and name.split(".")[0] in PRIVATE

    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and private(node.module):
            at = after_from[(node.lineno, column(node.lineno, node.col_offset))]
            edits.append((at, at, f"{namespace}."))
        elif isinstance(node, ast.Import):
            rebound = []
            for alias in node.names:
                if not private(alias.name):
                    continue
                start = (alias.lineno, column(alias.lineno, alias.col_offset))
                end = (alias.end_lineno, column(alias.end_lineno, alias.end_col_offset))
                if alias.asname is not None:
                    edits.append((start, start, f"{namespace}."))
                elif "." not in alias.name:
                    edits.append((start, end, f"{namespace}.{alias.name} as {alias.name}"))
                else:
                    edits.append((start, start, f"{namespace}."))
                    rebound.append(alias.name.split(".")[0])
            if rebound:
                at = (node.end_lineno, column(node.end_lineno, node.end_col_offset))
                edits.append((at, at, "".join(f"; from {namespace} import {name}" for name in dict.fromkeys(rebound))))
    offsets = [0]
    for line in lines:
        offsets.append(offsets[-1] + len(line))
    text = source
    for start, end, replacement in sorted(edits, reverse=True):
        text = text[:offsets[start[0] - 1] + start[1]] + replacement + text[offsets[end[0] - 1] + end[1]:]
    return text


@contextlib.contextmanager
def import_state_restored(module: str, namespace: str, package: Any) -> Iterator[None]:
    """Let pythonfmu's builder import the staged script here, and undo what that does to our imports.

    The builder checks the slave class against its own ``Fmi2Slave`` (3.0: ``Fmi3Slave``), so
    while it runs, ``<namespace>.pythonfmu`` is this process's pythonfmu (the FMU carries a
    copy of the same files). It puts the script's folder and a temporary copy of the FMU's
    files first on sys.path and imports the script; afterwards the script, the namespace, and
    anything imported from files now deleted are forgotten. An FMU of the same build that this
    process runs keeps its modules: they are set aside meanwhile. No bytecode is written into
    the staged files.
    """
    def private(name: str) -> bool:
        return name in (module, namespace) or name.startswith(f"{namespace}.")

    saved_path = list(sys.path)
    saved_bytecode = sys.dont_write_bytecode
    running = {name: sys.modules.pop(name) for name in [n for n in sys.modules if private(n)]}
    before = set(sys.modules)
    sys.dont_write_bytecode = True
    for name, loaded in list(sys.modules.items()):
        if name == package.__name__ or name.startswith(f"{package.__name__}."):
            sys.modules[f"{namespace}.{name}"] = loaded
    try:
        yield
    finally:
        sys.path[:] = saved_path
        sys.dont_write_bytecode = saved_bytecode
        for name in set(sys.modules) - before:
            origin = getattr(sys.modules[name], "__file__", None)
            if private(name) or (origin and not Path(origin).exists()):
                del sys.modules[name]
        sys.modules.update(running)


def with_preamble(source: str) -> str:
    """``source`` with :data:`PREAMBLE` after its docstring and ``__future__`` imports."""
    body = ast.parse(source).body
    line = 0
    for i, node in enumerate(body):
        docstring = i == 0 and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) \
            and isinstance(node.value.value, str)
        if not (docstring or (isinstance(node, ast.ImportFrom) and node.module == "__future__")):
            break
        line = node.end_lineno
    lines = source.splitlines(keepends=True)
    return "".join(lines[:line]) + PREAMBLE + "".join(lines[line:])
