"""Shared fixtures: the project FMUs, brought up to date once per session into fmus/dist."""

import functools

import pytest

from fmus import build


@pytest.fixture(scope="session", autouse=True)
def _project_fmus_up_to_date():
    # Before any test: a command that finds an FMU out of date builds it and says so on stderr
    # (fmus.build's note), which would precede the one message a failure-path test expects.
    build.update()


@pytest.fixture(scope="session")
def built():
    """A function: project FMU name -> path of its up-to-date ``fmus/dist/<name>.fmu``."""
    return functools.cache(build.ensure_built)


class _Designs(dict):
    """Shipped design examples, designed through ``orchestrate design`` on first use (the ``designed`` fixture):
    ``designs[example]`` with FMI 2.0 twins, ``designs[example, "3.0"]`` the same design with FMI 3.0
    twins (its ``native``, in a folder of their own)."""

    def __init__(self, factory, designed):
        super().__init__()
        self._factory = factory
        self._designed = designed

    def __missing__(self, key):
        from fmus import design as designer  # the designer (sympy): only for the tests that design

        if isinstance(key, tuple):  # the FMI 2.0 design's derivation and pythonfmu FMUs, other twins
            example, version = key
            made = designer.native_twins(self[example], version, self._factory.mktemp(f"{example}-{version}"))
        else:  # through `orchestrate design`, the design test_design_command and test_design_twolink read too
            outcome = self._designed(key)
            assert outcome.status == 0, outcome.err
            made = outcome.made
        self[key] = made
        return made


@pytest.fixture(scope="session")
def designs(tmp_path_factory, designed):
    """The design examples of the native twins' tests, once per session (tests/test_native*.py)."""
    return _Designs(tmp_path_factory, designed)


@pytest.fixture(params=["python", "compiled"])
def engine(request, monkeypatch):
    """Each master loop in turn, for the tests of the failure paths: the default of every Simulator
    of the test, and of the worker processes it starts (they inherit $ORCHESTRATE_ENGINE)."""
    from orchestrator.engine import kernel

    if request.param == "compiled" and kernel.choose("auto") != "compiled":
        pytest.skip(kernel.describe("auto"))
    monkeypatch.setenv(kernel.ENGINE_VARIABLE, request.param)
    return request.param


@pytest.fixture(scope="session")
def designed(tmp_path_factory):
    """A function: shipped example name -> tests/shared_designs.py's Designed, once per session; its folder is
    read, never written."""
    from shared_designs import design_example

    return functools.cache(functools.partial(design_example, tmp_path_factory.mktemp("designed")))
