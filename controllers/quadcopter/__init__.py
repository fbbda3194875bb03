"""The quadcopter's flight controllers (paper section 4.2): the NSTSMC, the FOSMC baseline, their tables.

- :mod:`.model`: the controllers' nominal model (53) and rotor convention;
- :mod:`.reference`: the flight reference and its derivatives;
- :mod:`.law`: the flight law both controllers fill (channels, horizontal part, allocation);
- :mod:`.nstsmc`: the NSTSMC (58)-(68); :mod:`.fosmc`: the fractional-order SMC baseline;
- :mod:`.params`: one parameter table per controller kind, and the law it builds.

Pure math (the standard library only); the FMU side of this plant is :mod:`fmus.quadcopter`.
"""

from .fosmc import CascadeHorizontal, CascadeTerms, FractionalChannel, FractionalGains
from .law import (ENVELOPE, Channel, ChannelDemand, FlightEstimators, FlightLaw, FlightOutput, Horizontal,
                  HorizontalDemand, soft_clamp)
from .model import QuadcopterModel, RotorLimits, inverse_mixing, mixing
from .nstsmc import AxisGains, AxisTerms, FixedTimeChannel, NestedHorizontal, TiltJet, axis_terms, tilt_jet
from .params import KINDS, parameters, quadcopter_law
from .reference import FlightReference, FlightSample, FlightShape, check_reference

__all__ = [
    "ENVELOPE",
    "QuadcopterModel",
    "mixing",
    "inverse_mixing",
    "RotorLimits",
    "FlightShape",
    "FlightReference",
    "FlightSample",
    "soft_clamp",
    "TiltJet",
    "tilt_jet",
    "AxisGains",
    "AxisTerms",
    "axis_terms",
    "ChannelDemand",
    "Channel",
    "FixedTimeChannel",
    "FractionalGains",
    "FractionalChannel",
    "HorizontalDemand",
    "Horizontal",
    "NestedHorizontal",
    "CascadeTerms",
    "CascadeHorizontal",
    "FlightEstimators",
    "FlightOutput",
    "FlightLaw",
    "check_reference",
    "KINDS",
    "parameters",
    "quadcopter_law",
]
