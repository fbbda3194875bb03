"""The engine's buffer layout (orchestrator.engine.layout) from model descriptions alone, no FMU instantiated."""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType

import pytest
from fmpy.model_description import ModelDescription, ScalarVariable

from orchestrator.engine.layout import layout, resolve_record
from orchestrator.errors import ConfigError
from orchestrator.system.fmu import Model
from orchestrator.system.model import Component, Connection, MasterSettings, System


def _model(name: str, *variables: tuple[str, int, str, str]) -> Model:
    found = {n: ScalarVariable(name=n, valueReference=vr, type=kind, causality=causality)
             for n, vr, kind, causality in variables}
    return Model(Path(f"{name}.fmu"), ModelDescription(), MappingProxyType(found))


MODELS = {
    "plant": _model("Plant", ("x", 0, "Real", "output"), ("v", 1, "Real", "output"), ("u", 2, "Real", "input"),
                    ("mode", 3, "Integer", "output"), ("ok", 4, "Boolean", "output")),
    "controller": _model("Controller", ("x", 10, "Real", "input"), ("v", 11, "Real", "input"),
                         ("u", 12, "Real", "output"), ("mode", 13, "Integer", "input")),
}
SYSTEM = System(
    (Component("plant", Path("Plant.fmu")), Component("controller", Path("Controller.fmu"))),
    (Connection("plant.v", "controller.v"), Connection("plant.x", "controller.x"),
     Connection("controller.u", "plant.u"), Connection("plant.mode", "controller.mode")),
    MasterSettings(stop_time=1.0, step_size=0.1),
)


def test_connected_outputs_come_first_in_connection_order_then_the_recorded() -> None:
    recorded = resolve_record(MODELS, ["plant", "controller"], ["plant.*"])
    plan = layout(SYSTEM, MODELS, recorded)
    assert plan.names["Real"] == ("plant.v", "plant.x", "controller.u")
    assert plan.names["Integer"] == ("plant.mode",)
    assert plan.names["Boolean"] == ("plant.ok",)
    # plant reads its Reals at every step; its Integer is connected (every step), its Boolean only on the grid.
    assert plan.reads["plant"] == (("Real", (1, 0), 0, 2, 2), ("Integer", (3,), 0, 1, 1), ("Boolean", (4,), 0, 1, 0))
    assert plan.reads["controller"] == (("Real", (12,), 2, 1, 1),)


def test_inputs_take_their_sources_slots() -> None:
    plan = layout(SYSTEM, MODELS, [])
    assert plan.writes["controller"] == (("Real", (11, 10), (0, 1)), ("Integer", (13,), (0,)))
    assert plan.writes["plant"] == (("Real", (2,), (2,)),)


def test_records_point_at_the_recorded_slots_in_recording_order() -> None:
    recorded = resolve_record(MODELS, ["plant", "controller"], ["controller.u", "plant.ok", "plant.x", "controller.x"])
    plan = layout(SYSTEM, MODELS, recorded)
    assert plan.names["Real"] == ("plant.v", "plant.x", "controller.u", "controller.x")
    assert dict(plan.records) == {"Real": (2, 1, 3), "Integer": (), "Boolean": (0,)}
    assert plan.recorded == (("controller.u", "Real", False), ("plant.ok", "Boolean", True),
                             ("plant.x", "Real", False), ("controller.x", "Real", False))


def test_star_records_every_output_of_every_instance_once() -> None:
    recorded = resolve_record(MODELS, ["plant", "controller"], ["*", "plant.x"])
    assert [f"{r.instance}.{r.variable.name}" for r in recorded] == [
        "plant.x", "plant.v", "plant.mode", "plant.ok", "controller.u"]


@pytest.mark.parametrize(("record", "message"), [
    ("plant.x", "record: expected a list of names, received the string 'plant.x'"),
    (["plant"], "record: expected 'instance.variable', 'instance.\\*' or '\\*', received 'plant'"),
    (["plnt.x"], "unknown instance 'plnt' in record; did you mean 'plant'"),
    (["plant.xx"], "unknown variable of plant \\(Plant.fmu\\) 'xx' in record; did you mean 'x'"),
])
def test_a_bad_record_names_the_entry_and_the_fix(record: object, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        resolve_record(MODELS, ["plant", "controller"], record)
