"""Plant physics: pure dynamics functions, frozen parameter dataclasses, a fixed-step integrator.

Nothing here knows of FMI; it needs the standard library only, so it runs inside any FMU.
"""

__all__ = ["cart_pendulum", "integrate", "quadcopter", "validation"]
