"""Native twins: a design's FMUs as self-contained C FMUs (docs/fmu-hosts.md, "Native twins").

``ccode`` writes the plant-specific ``model.c`` from a derivation (sympy, so never in an FMU),
``build`` compiles and zips a twin, ``runtime/`` is the hand-written C every twin carries.
"""
