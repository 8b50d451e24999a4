"""The foot of the true prototype: its geometry, the load-cell positions and its mass
(Caballero et al. 2004, sec. 3).  A module of its own, importing nothing heavy, so that the
command line's help reads the foot's defaults at once; :mod:`biped_zmp.model.params`
re-exports it."""

from dataclasses import dataclass

from biped_zmp.util.validation import check_fields_non_negative, check_fields_positive, require

__all__ = ["FootParams"]


@dataclass(frozen=True)
class FootParams:
    """The foot, rigidly carried by the platform through two load cells (front and rear)."""

    rear_edge_position_m: float = -0.10  # forward coordinate of the heel edge
    front_edge_position_m: float = 0.10  # forward coordinate of the toe edge
    rear_cell_position_m: float = -0.10
    front_cell_position_m: float = 0.10
    ankle_height_m: float = 0.06  # sole to ankle axis
    mass_kg: float = 6.65  # both feet + force plate + load cells; sets eq. 9's DC gain
    com_position_m: float = 0.0  # forward
    com_height_m: float = 0.03
    inertia_about_com_kg_m2: float = 0.006
    load_height_m: float = 0.03  # height above the sole of masses placed on the foot

    def __post_init__(self):
        check_fields_positive(self, "ankle_height_m", "mass_kg", "inertia_about_com_kg_m2")
        check_fields_non_negative(self, "com_height_m", "load_height_m")
        require(
            self.front_edge_position_m > self.rear_edge_position_m,
            "FootParams.front_edge_position_m",
            f"> rear_edge_position_m = {self.rear_edge_position_m}",
            self.front_edge_position_m,
        )
        length = self.length_m
        for name in ("rear_cell_position_m", "front_cell_position_m"):
            value = getattr(self, name)
            require(
                self.rear_edge_position_m <= value <= self.front_edge_position_m,
                f"FootParams.{name}",
                f"[{self.rear_edge_position_m}, {self.front_edge_position_m}] (on the foot)",
                value,
            )
        # The cells are the support: they must span at least half of the foot, or the
        # normalised ZMP (+-1 at the edges) would leave the measurable range long before
        # the foot edge.
        span = self.front_cell_position_m - self.rear_cell_position_m
        require(
            span >= 0.5 * length,
            "FootParams.front_cell_position_m - rear_cell_position_m",
            f">= half the foot length ({0.5 * length:.4g} m): the load cells must span the foot",
            span,
        )

    @property
    def length_m(self) -> float:
        """Heel-to-toe length of the foot [m]."""
        return self.front_edge_position_m - self.rear_edge_position_m

    @property
    def centre_position_m(self) -> float:
        """Forward position of the foot's middle [m] (the normalised ZMP's zero)."""
        return 0.5 * (self.front_edge_position_m + self.rear_edge_position_m)
