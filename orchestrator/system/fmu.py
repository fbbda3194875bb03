"""FMU archives: reading and checking one (:func:`read_model`), and finding a project FMU (:func:`resolve_fmu`).

Every command reads FMUs through :func:`read_model`: a member that would land outside the
extraction folder is refused, not sanitised; so is one that fails its checksum, and an FMU
without a binary for this platform. FMI 3.0 variables are presented with the FMI 2.0 type
names the engine addresses (Float64 is Real, Int32 is Integer).
"""

from __future__ import annotations

import functools
import stat
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from types import MappingProxyType
from xml.etree import ElementTree

import attrs
from fmpy import platform as fmi2_platform, platform_tuple as fmi3_platform, sharedLibraryExtension
from fmpy.model_description import ModelDescription, ScalarVariable, ValidationError, read_model_description

from ..errors import ConfigError, unknown_name
from .model import FMI_VERSIONS

__all__ = ["Model", "read_model", "resolve_fmu"]


@dataclass(frozen=True)
class Model:
    """The interface of one FMU file: its model description and its variables by name."""

    path: Path
    description: ModelDescription
    variables: Mapping[str, ScalarVariable]

    def variable(self, instance: str, name: str, where: str = "") -> ScalarVariable:
        """Return the variable ``name``, or raise ConfigError suggesting the closest names."""
        try:
            return self.variables[name]
        except KeyError:
            raise unknown_name(f"variable of {instance} ({self.path.name})", name, self.variables, where) from None

    @property
    def units(self) -> dict[str, str]:
        """The unit of every variable that declares one (its own, else its declared type's), by name."""
        found = {}
        for name, variable in self.variables.items():
            unit = variable.unit or getattr(variable.declaredType, "unit", None)
            if unit:
                found[name] = unit
        return found


# FMI 3.0 scalar types the engine handles -> their FMI 2.0 names (same C types). An FMI 3.0
# Enumeration is an Int64, which nothing here transfers.
_FMI3_TYPES = {"Float64": "Real", "Int32": "Integer", "Enumeration": "Int64"}


def _as_fmi2_type(variable: ScalarVariable) -> ScalarVariable:
    """An FMI 3.0 variable as the engine addresses it: Float64 is Real, Int32 is Integer.

    Other types (Float32, Int64, arrays as ``Float64[]``...) keep or get names that no
    connection, record or start value accepts, so using them is a ConfigError.
    """
    kind = f"{variable.type}[]" if variable.dimensions else _FMI3_TYPES.get(variable.type, variable.type)
    return variable if kind == variable.type else attrs.evolve(variable, type=kind)


@functools.lru_cache(maxsize=64)
def _read_model(path: Path, _mtime_ns: int, _size: int) -> Model:
    description = read_model_description(str(path))
    if description.coSimulation is None:
        raise ConfigError(f"FMU {path} has no Co-Simulation interface; expected a Co-Simulation FMU")
    variables = description.modelVariables
    if description.fmiVersion == "3.0":
        variables = [_as_fmi2_type(v) for v in variables]
    return Model(path, description, MappingProxyType({v.name: v for v in variables}))


def _check_members(archive: zipfile.ZipFile, fmu: str) -> None:
    # fmpy.extract would quietly sanitise such a member; a tampered FMU is refused instead.
    for info in archive.infolist():
        name = info.filename
        link = stat.S_ISLNK(info.external_attr >> 16)
        if link or "\\" in name or ":" in name or name.startswith("/") or ".." in PurePosixPath(name).parts:
            raise ConfigError(f"{fmu}: archive member {name!r} would be extracted outside the FMU's folder; "
                              f"expected relative paths without '..' (refusing the archive)")


@functools.lru_cache(maxsize=64)
def _check_checksums(path: Path, _mtime_ns: int, _size: int) -> None:
    # fmpy.extract would stop at a damaged member with zipfile's traceback, in every run.
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            try:
                with archive.open(info) as member:
                    while member.read(1 << 20):
                        pass
            except (zipfile.BadZipFile, zlib.error, EOFError) as exc:
                raise ConfigError(f"{path}: archive member {info.filename!r} is damaged ({exc}); expected an intact "
                                  f"FMU: rebuild or download it again") from None


def _check_binary(model: Model, where: str) -> None:
    """Refuse an FMU without a shared library for this platform, where fmpy will look for it."""
    description = model.description
    folder = fmi3_platform if description.fmiVersion == "3.0" else fmi2_platform
    library = f"binaries/{folder}/{description.coSimulation.modelIdentifier}{sharedLibraryExtension}"
    with zipfile.ZipFile(model.path) as archive:
        names = archive.namelist()
    if library in names:
        return
    platforms = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2
                        and n.split("/")[1]})
    has = f"it has binaries for {', '.join(platforms)} only" if platforms else "it has no binaries at all"
    raise ConfigError(f"{where}: no binary for this platform ({folder}): expected {library} in the archive, but "
                      f"{has}; expected an FMU built for {folder}")


def read_model(path: Path, owner: str = "") -> Model:
    """Read and check an FMU's model description (cached per file version).

    Args:
        path: the FMU file.
        owner: who refers to the file, for messages (e.g. ``"component 'plant'"``).

    Raises:
        ConfigError: missing file, not a zip, a member that would be extracted outside the
            FMU's folder (absolute, ``..``, a drive, a backslash or a symbolic link), no
            modelDescription.xml, a member that fails its checksum, FMI version not 2.0 or
            3.0, invalid model description, no Co-Simulation interface, or no binary for this
            platform.
    """
    path = Path(path).resolve()
    of = f" (FMU of {owner})" if owner else ""
    if not path.is_file():
        raise ConfigError(f"FMU file {path}{of} does not exist")
    if not zipfile.is_zipfile(path):
        raise ConfigError(f"{path}{of} is not an FMU: expected a zip archive")
    file_version = path.stat()
    _check_checksums(path, file_version.st_mtime_ns, file_version.st_size)
    with zipfile.ZipFile(path) as archive:
        _check_members(archive, f"{path}{of}")
        if "modelDescription.xml" not in archive.namelist():
            raise ConfigError(f"{path}{of} is not an FMU: expected modelDescription.xml at the root of the archive")
        try:
            root = ElementTree.fromstring(archive.read("modelDescription.xml"))
        except ElementTree.ParseError as exc:
            raise ConfigError(f"{path}{of}: modelDescription.xml is not valid XML ({exc})") from None
    version = root.get("fmiVersion")
    if version not in FMI_VERSIONS:
        raise ConfigError(f"{path}{of} is an FMI {version} FMU; expected FMI {' or '.join(FMI_VERSIONS)} "
                          f"(Co-Simulation)")
    try:
        model = _read_model(path, file_version.st_mtime_ns, file_version.st_size)
    except ValidationError as exc:
        raise ConfigError(f"{path}{of}: invalid model description: {exc}") from None
    _check_binary(model, f"{path}{of}")
    return model



def resolve_fmu(reference: str, base_dir: Path, fmi_version: str | None = None) -> Path:
    """Resolve an ``fmu`` entry: a bare name is a project FMU (built on demand), else a path.

    Args:
        reference: the entry, e.g. ``"CartPendulum"`` or ``"../fmus/Gain.fmu"``.
        base_dir: directory that relative paths are relative to (the TOML file's).
        fmi_version: for a project FMU, the build to use (``"2.0"`` when None, or ``"3.0"``);
            a file's version is in its model description, so a path takes none.
    """
    if "/" in reference or "\\" in reference or reference.endswith(".fmu"):
        if fmi_version is not None:
            raise ConfigError(f"fmi_version of {reference!r}: expected none for an FMU file (its model "
                              f"description has it), received {fmi_version!r}")
        path = Path(reference).expanduser()
        return path if path.is_absolute() else base_dir / path
    version = "2.0" if fmi_version is None else fmi_version
    if version not in FMI_VERSIONS:
        raise unknown_name("FMI version", version, FMI_VERSIONS, f"of project FMU {reference!r}")
    # Imported here, not at the top: a worker process reads FMUs by path and must not load the
    # builder and pythonfmu. FMUs carry our packages under a namespace of their own
    # (``_nstsmc_<tag>``), so an FMU instantiated earlier cannot shadow this import.
    from fmus import build

    names = build.available(fmi_version=version)
    if reference not in names:
        kind = "project FMU" if version == "2.0" else f"project FMU (FMI {version})"
        raise unknown_name(kind, reference, names, "(a bare fmu name; give a path to use a file)")
    return Path(build.ensure_built(reference, fmi_version=version))

