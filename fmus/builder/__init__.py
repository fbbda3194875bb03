"""The parts of :mod:`fmus.build`, one job each; :mod:`fmus.build` is the only module that uses them.

- :mod:`.private`: each FMU's own names for its Python (the import rewrite, the script's preamble);
- :mod:`.archive`: the model description's completion and the reproducible zip;
- :mod:`.binary`: what is changed in pythonfmu's Linux binary, and why.
"""

__all__ = ["archive", "binary", "private"]
