"""The parts of :mod:`fmus.build`, one job each; :mod:`fmus.build` uses them all, :mod:`fmus.design` :mod:`.scripts` too.

- :mod:`.private`: each FMU's own names for its Python (the import rewrite, the script's preamble);
- :mod:`.archive`: the model description's completion and the reproducible zip;
- :mod:`.binary`: what is changed in pythonfmu's Linux binary, and why;
- :mod:`.scripts`: the project FMUs' declarations found, and each one's script rendered from the one template.
"""

__all__ = ["archive", "binary", "private", "scripts"]
