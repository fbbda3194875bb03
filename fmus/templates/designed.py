"""The FMUs of the designed plant designed_plant, declared once: fmus.design copies this file with its names.

Each FMU's script is fmus/templates/fmu.py rendered from these declarations, as for the
project's own FMUs; what the four are: fmus.designed_adapter.declarations. Only the plant's
package name (``designed_plant``) and ``STOP_TIME`` are replaced.
"""

from controllers.designed.designed_plant import law
from fmus.designed.designed_plant import physics
from fmus.designed_adapter import declarations

__all__ = ["STOP_TIME", "FMUS"]

STOP_TIME = 15.0  # [s] the description's stop_time: the FMUs' default experiment
FMUS = declarations(law, physics.dynamics, STOP_TIME)
