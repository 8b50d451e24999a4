"""The design layer: H-infinity synthesis, BST reduction, uncertainty cover, robustness."""

__all__ = []
