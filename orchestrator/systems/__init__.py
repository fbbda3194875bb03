"""Built-in systems: TOML files addressed by name (see :func:`orchestrator.system.load_system`)."""

__all__: list[str] = []
