"""The control layer: the sliding-mode inner loop and the H-infinity ZMP outer loop."""

__all__ = []
