"""biped_zmp: robust cascade ZMP control of a SMART-actuated biped prototype.

A reproduction of Caballero, Armada and Akinfiev, "Robust Cascade Controller for Nonlinearly
Actuated Biped Robots", IJRR 2004, as Drake systems with python-control analysis.
"""

from importlib.metadata import PackageNotFoundError, version

__all__ = ["__version__"]

try:
    __version__ = version("biped_zmp")
except PackageNotFoundError:  # run from a source tree that is not installed
    __version__ = "0+unknown"
