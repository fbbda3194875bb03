"""The co-simulation engine: :mod:`.result` (what a run gives back, a leaf), :mod:`.layout` (the pure
buffer layout) and :mod:`.simulator` (the fixed-step master). It imports the system layer only."""

__all__: list[str] = []
