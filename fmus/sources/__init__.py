"""FMUs of no plant (:mod:`.declared`): signal sources and measurement chains any system can use."""

__all__ = ["declared"]
