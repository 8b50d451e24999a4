"""The sysid layer: linearization and simulated identification of the prototype."""

__all__ = []
