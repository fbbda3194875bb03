"""The fast Real get/set of the project FMUs (fmus.slave.Kit.fast_reals) agree with pythonfmu's own.

The slaves are the FMU classes of the FMU scripts (rendered from their declarations,
fmus/<plant>/declared.py) as plain Python objects: the methods the FMU's C layer calls are the same.
"""

from __future__ import annotations

import pytest
from pythonfmu import Integer

from fmus.build import available, fmu_class


def slave_of(name: str):
    return fmu_class(name)(instance_name=name)


def reals(slave, *causalities: str) -> list[int]:
    return [vr for vr, v in slave.vars.items()
            if type(v).__name__ in ("_UnitReal", "Real") and v.causality.name in causalities]


@pytest.mark.parametrize("name", available())
def test_get_and_set_equal_the_packages_for_every_real(name: str) -> None:
    slave = slave_of(name)
    assert {"get_real", "set_real"} <= vars(slave).keys()  # installed on the instance, over the package's
    package = type(slave)
    every = reals(slave, "parameter", "input", "output")
    assert slave.get_real(every) == package.get_real(slave, every)  # before initialization
    inputs = reals(slave, "input")
    slave.exit_initialization_mode()
    slave.set_real(inputs, [0.01 * (i + 1) for i in range(len(inputs))])
    assert slave.do_step(0.0, 1e-3)
    assert slave.get_real(every) == package.get_real(slave, every)
    assert slave.get_real(inputs) == [0.01 * (i + 1) for i in range(len(inputs))]


def test_other_value_references_get_the_packages_errors() -> None:
    slave = slave_of("QuadcopterNSTSMC")
    package = type(slave)
    integer = next(vr for vr, v in slave.vars.items() if isinstance(v, Integer))
    output = reals(slave, "output")[0]
    for call in (slave.get_real, lambda vrs: package.get_real(slave, vrs)):
        with pytest.raises(TypeError, match=f"valueReference={integer} is not of type Real"):
            call([output, integer])
    with pytest.raises(TypeError):  # an output computed by a getter has no setter
        slave.set_real([output], [1.0])
    with pytest.raises(KeyError):
        slave.get_real([len(slave.vars)])
