"""The model layer: the simulated prototype (SMART linkages, plant, sensors, disturbances)."""

__all__ = []
