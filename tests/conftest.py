"""Shared fixtures: the project FMUs, built (when out of date) once per session into fmus/dist."""

import functools

import pytest

from fmus.build import ensure_built


@pytest.fixture(scope="session")
def built():
    """A function: project FMU name -> path of its up-to-date ``fmus/dist/<name>.fmu``."""
    return functools.cache(ensure_built)
