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
    """Shipped design examples, designed with their native twins on first use (no check run):
    ``designs[example]`` with FMI 2.0 twins, ``designs[example, "3.0"]`` the same design with FMI 3.0
    twins (its ``native``, in a folder of their own)."""

    def __init__(self, factory):
        super().__init__()
        self._factory = factory

    def __missing__(self, key):
        from fmus import design as designer  # the designer (sympy): only for the tests that design

        if isinstance(key, tuple):  # the FMI 2.0 design's derivation and pythonfmu FMUs, other twins
            example, version = key
            made = designer.native_twins(self[example], version, self._factory.mktemp(f"{example}-{version}"))
        else:
            made = designer.design(build.ROOT / "controllers" / "design" / "examples" / f"{key}.toml",
                                   self._factory.mktemp(key))
        self[key] = made
        return made


@pytest.fixture(scope="session")
def designs(tmp_path_factory):
    """The design examples of the native twins' tests, once per session (tests/test_native*.py)."""
    return _Designs(tmp_path_factory)


@pytest.fixture(params=["python", "compiled"])
def engine(request, monkeypatch):
    """Each master loop in turn, for the tests of the failure paths: the default of every Simulator
    of the test, and of the worker processes it starts (they inherit $ORCHESTRATE_ENGINE)."""
    from orchestrator.engine import kernel

    if request.param == "compiled" and kernel.choose("auto") != "compiled":
        pytest.skip(kernel.describe("auto"))
    monkeypatch.setenv(kernel.ENGINE_VARIABLE, request.param)
    return request.param
