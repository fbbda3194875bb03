"""The project FMUs' scripts: found in the plants' declarations, rendered from one template.

Every ``fmus/<folder>/declared.py`` (a plant's, or ``fmus/sources/`` for FMUs of no plant)
holds ``FMUS``, name -> :class:`fmus.declared.FmuDeclaration`. :func:`declarations` collects
them for one FMI version; :func:`render` makes an FMU's script from :data:`TEMPLATE`, a
working script (the cart-pendulum plant's) in which only its names, docstrings and the FMI
version's package are replaced: every FMU's script is that one tested source, a plain class a
user can open inside the FMU (``resources/<Name>_<tag>.py``).
"""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path
from typing import NamedTuple

from fmus.declared import FmuDeclaration

__all__ = ["TEMPLATE", "Declaration", "declarations", "render"]

TEMPLATE = Path("fmus") / "templates" / "fmu.py"
"""The one script every project FMU's is rendered from (relative to the project root)."""

_PROJECT = Path(__file__).resolve().parents[2]
_PACKAGES = {"2.0": ("pythonfmu", "Fmi2Slave", "fmus.fmi"), "3.0": ("pythonfmu3", "Fmi3Slave", "fmus.fmi3")}
_TEMPLATE_NAME = "CartPendulum"  # the template's own FMU, declared in:
_TEMPLATE_MODULE = "fmus.cart_pendulum.declared"


class Declaration(NamedTuple):
    """One project FMU as declared: where, and what."""

    path: Path  # the declaring file, fmus/<folder>/declared.py
    module: str  # its module, e.g. fmus.cart_pendulum.declared
    declared: FmuDeclaration


_LOADED: dict[Path, tuple[tuple[int, int], dict[str, FmuDeclaration]]] = {}


def _load(root: Path, path: Path, module: str) -> dict[str, FmuDeclaration]:
    """``FMUS`` of the declaring file ``path``, read again only when the file changed."""
    stat = path.stat()
    stamp = (stat.st_mtime_ns, stat.st_size)
    cached = _LOADED.get(path)
    if cached is not None and cached[0] == stamp:
        return cached[1]
    if root.resolve() == _PROJECT:  # this project's: the module its FMU classes import
        found = dict(importlib.import_module(module).FMUS)
    else:  # another root's (a copy of the project): its own file, under a name of its own
        spec = importlib.util.spec_from_file_location(f"_declared_{len(_LOADED)}_{path.parent.name}", path)
        loaded = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(loaded)
        found = dict(loaded.FMUS)
    _LOADED[path] = (stamp, found)
    return found


def declarations(root: Path, fmi_version: str) -> dict[str, Declaration]:
    """Name -> :class:`Declaration` of every project FMU under ``root`` built for ``fmi_version``, in name order.

    Raises:
        ValueError: two declarations of one name in different files.
    """
    found: dict[str, Declaration] = {}
    for path in sorted((root / "fmus").glob("*/declared.py")):
        if path.parent.name == "dist":
            continue
        module = f"fmus.{path.parent.name}.declared"
        for name, declared in _load(root, path, module).items():
            if fmi_version not in declared.fmi_versions:
                continue
            if name in found:
                raise ValueError(f"FMU {name} (FMI {fmi_version}): expected one declaration, received "
                                 f"{found[name].path.relative_to(root)} and {path.relative_to(root)}; rename one")
            found[name] = Declaration(path, module, declared)
    return dict(sorted(found.items()))


def render(declaration: Declaration, fmi_version: str, root: Path = _PROJECT) -> str:
    """The script of the FMU ``declaration``: ``root``'s :data:`TEMPLATE` with its names, docstrings and FMI package."""
    text = (root / TEMPLATE).read_text(encoding="utf-8")
    declared, module = declaration.declared, declaration.module
    name = declared.name
    package, slave, kit = _PACKAGES[fmi_version]
    tree = ast.parse(text)
    title = text.splitlines()[0]  # the docstring's first line: the FMU's name, FMI version and description
    summary = ast.get_docstring(next(node for node in tree.body if isinstance(node, ast.ClassDef)))
    for old, new in ((title, f'"""{name} (FMI {fmi_version}): {declared.description}.'),
                     (f'FMUS["{_TEMPLATE_NAME}"] of {_TEMPLATE_MODULE}.', f'FMUS["{name}"] of {module}.'),
                     ("from pythonfmu import Fmi2Slave", f"from {package} import {slave}"),
                     (f"from {_TEMPLATE_MODULE} import FMUS", f"from {module} import FMUS"),
                     ("from fmus.fmi import Declared", f"from {kit} import Declared"),
                     (f'__all__ = ["{_TEMPLATE_NAME}"]', f'__all__ = ["{name}"]'),
                     (f"class {_TEMPLATE_NAME}(Declared, Fmi2Slave):", f"class {name}(Declared, {slave}):"),
                     (f'    """{summary}"""', f'    """{declared.summary}"""'),
                     (f'declaration = FMUS["{_TEMPLATE_NAME}"]', f'declaration = FMUS["{name}"]')):
        if text.count(old) != 1:
            raise AssertionError(f"{root / TEMPLATE}: expected {old!r} once")
        text = text.replace(old, new)
    return text
