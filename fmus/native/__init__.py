"""Native twins: a design's FMUs as self-contained C FMUs (docs/fmu-hosts.md, "Native twins").

``ccode`` writes the plant-specific ``model.c`` from a derivation (sympy, so never in an FMU),
``build`` compiles and zips a twin (FMI 2.0 or 3.0), ``fmi3`` writes an FMI 3.0 twin's model
description, ``runtime/`` is the hand-written C every twin carries.
"""
