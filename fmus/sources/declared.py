"""The FMUs of no plant, declared once: :mod:`fmus.build` renders each one's script from them.

The Sensor: four channels u_i in, their measurements y_i out; the chain: :mod:`fmus.sensor`. The
Signal: a sine or a smooth step out, to drive another FMU's input (:mod:`fmus.sources.signal`).
"""

from __future__ import annotations

from fmus.declared import FmuDeclaration, catalogue
from fmus.sensor_adapter import SensorAdapter
from fmus.sources.signal import SignalAdapter

__all__ = ["FMUS"]

FMUS = catalogue(
    FmuDeclaration("Sensor",
                   "Measurement chain per channel: seeded Gaussian noise, quantiser, first-order low-pass, delay",
                   "Per-channel Gaussian noise (seeded), quantisation, a first-order low-pass, a delay of whole steps.",
                   SensorAdapter),
    FmuDeclaration("Signal", "A closed-form signal of time: constant, sine or smooth step (C6)",
                   "One signal y(t) = offset + amplitude * shape(t - start), at each communication point.",
                   SignalAdapter),
)
"""Name -> declaration of every FMU of no plant."""
