"""Systems: the data model, FMU archives, start values, and the formats a system is read from or written to.

Modules, lowest first: :mod:`.model` (the frozen data classes), :mod:`.fmu` (reading and
checking an FMU archive), :mod:`.values` (the one start-value conversion), :mod:`.check`
(a system against its FMUs), :mod:`.serial` (a system as plain data), :mod:`.builtin` (the
built-in system files), the formats :mod:`.toml`, :mod:`.ssp` and :mod:`.container`, and
:mod:`.loader` above the formats. This package imports nothing of the engine, studies,
results or runs.
"""

__all__: list[str] = []
