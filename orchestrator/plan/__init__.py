"""The plan of a study: what a sweep or a tuning asks for, loaded and checked, never run: :mod:`.expand` (axes to
runs), :mod:`.metrics` (a run's scores), :mod:`.sweep` and :mod:`.tune` (the files and their plans),
:mod:`.sources` (a system or a sweep file as an SSP archive). Imports the engine (its record check),
the system layer and :mod:`orchestrator.results.schema` (the results folder's names), never the runs."""

__all__: list[str] = []
