"""A system checked against its FMUs: every name, causality and type (:func:`check_system`).

A system is checked once, where it is loaded; what comes later asks for the models of a
checked system with :func:`models_of`, which reads them (cached per file version) and
checks nothing again.
"""

from __future__ import annotations

from ..errors import ConfigError
from .fmu import Model, read_model
from .model import TRANSFER_TYPES, System
from .values import check_start

__all__ = ["check_system", "models_of", "system_units"]


def models_of(system: System) -> dict[str, Model]:
    """The model of each instance of an already checked system, by instance name."""
    return {c.name: read_model(c.fmu, f"component {c.name!r}") for c in system.components}


def system_units(system: System) -> dict[str, str]:
    """The unit of every variable of an already checked system that declares one, by ``instance.variable``."""
    return {f"{instance}.{name}": unit for instance, model in models_of(system).items()
            for name, unit in model.units.items()}


def check_system(system: System) -> dict[str, Model]:
    """Check every name, causality and type of ``system`` against its FMUs.

    Returns:
        The model of each instance, by instance name.
    """
    models = models_of(system)
    for component in system.components:
        for name, value in component.start.items():
            where = f"in the start values of {component.name}"
            check_start(models[component.name], component.name, name, value, where)
    for connection in system.connections:
        source = models[connection.source_instance].variable(
            connection.source_instance, connection.source_variable, f"in connection {connection}")
        target = models[connection.target_instance].variable(
            connection.target_instance, connection.target_variable, f"in connection {connection}")
        for end, variable, causality in (("source", source, "output"), ("target", target, "input")):
            if variable.causality != causality:
                raise ConfigError(
                    f"connection {connection}: the {end} must have causality {causality!r}, "
                    f"received {variable.causality!r}"
                )
        if source.type != target.type:
            raise ConfigError(
                f"connection {connection}: type mismatch, expected the same FMI type at both ends, "
                f"received {source.type} -> {target.type}"
            )
        if source.type not in TRANSFER_TYPES:
            raise ConfigError(
                f"connection {connection}: cannot connect {source.type} variables; "
                f"expected one of {', '.join(TRANSFER_TYPES)}"
            )
    return models

