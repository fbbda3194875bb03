"""Pure control math for the NSTSMC and its baselines; nothing here knows of FMI."""

from .errors import ControllerError, GainError
from .fixed_time import FixedTimeGains, ReachingGains, chi, chi_coefficients, exponents, phi, reaching_law
from .rbf import RBFEstimator, RBFSettings
from .reference import Reference, Shape

__all__ = [
    "ControllerError",
    "GainError",
    "FixedTimeGains",
    "ReachingGains",
    "chi",
    "chi_coefficients",
    "exponents",
    "phi",
    "reaching_law",
    "RBFEstimator",
    "RBFSettings",
    "Reference",
    "Shape",
]
