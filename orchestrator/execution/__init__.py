"""Executing studies: :mod:`.worker` (the worker processes), :mod:`.executors` (local and Dask),
:mod:`.sweep` (a sweep session) and :mod:`.tune` (a tuning session). The top of the stack below the
front ends (:mod:`orchestrator.cli`, :mod:`orchestrator.api`)."""

__all__: list[str] = []
