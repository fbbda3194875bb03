"""Built-in systems: TOML files addressed by name (found only through :func:`orchestrator.system.builtin.builtin_folder`)."""

__all__: list[str] = []
