"""The paper layer: the numbers and models printed in Caballero et al. 2004, as data."""

__all__ = []
