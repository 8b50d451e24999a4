"""A roundoff ensemble over the paper's experiments (Caballero et al. 2004, secs. 8-10): the
same runs from initial states a few 1e-12 motor rad apart, which is what another x86-64
CPU's roundoff does to them (the saturated relay inner loop amplifies it).  A printed claim
value is reproducible when every member prints it the same; the spread of each value is
what ``docs/experiments.md`` reports beside it."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from biped_zmp.experiments.results import Claim
from biped_zmp.experiments.runs import EXPERIMENTS, run_experiment
from biped_zmp.experiments.scenarios import ScenarioSet, load_scenario
from biped_zmp.model.calibrations import DEFAULT_CALIBRATION, calibrated_prototype

__all__ = ["PERTURBATION_MOTOR_RAD", "perturbed", "EnsembleValue", "run_ensemble", "spreads"]

#: The initial-state step between ensemble members [motor rad of the ankle]: far below any
#: physical tolerance, about what a different order of floating-point operations gives.
PERTURBATION_MOTOR_RAD = 1e-12


def perturbed(sset: ScenarioSet, offset_motor_rad: float) -> ScenarioSet:
    """``sset`` with every case's initial ankle angle moved by ``offset_motor_rad``."""
    return dataclasses.replace(
        sset,
        cases=[
            dataclasses.replace(
                c,
                initial_ankle_offset_motor_rad=c.initial_ankle_offset_motor_rad + offset_motor_rad,
            )
            for c in sset.cases
        ],
    )


def run_ensemble(
    members: int = 3,
    names=EXPERIMENTS,
    out_dir=None,
    progress=None,
    jobs: int = 1,
    calibration: str = DEFAULT_CALIBRATION,
    backend: str = "kernel",
    step_motor_rad: float = PERTURBATION_MOTOR_RAD,
) -> list[list[Claim]]:
    """The claims of ``members`` runs of the experiments ``names``, member k started
    ``k * step_motor_rad`` away (member 0 is the unperturbed run)."""
    params = calibrated_prototype(calibration)
    out = []
    for k in range(members):
        claims = []
        for name in names:
            sset = perturbed(load_scenario(name, params), k * step_motor_rad)
            claims += run_experiment(sset, out_dir, progress, jobs, calibration, backend).claims
        out.append(claims)
    return out


@dataclass(frozen=True)
class EnsembleValue:
    """One printed value over the ensemble: the texts the members print, and the range of
    its number."""

    claim: str
    name: str
    printed: tuple[str, ...]
    low: float | None
    high: float | None

    @property
    def reproducible(self) -> bool:
        return len(set(self.printed)) == 1

    @property
    def spread(self) -> float | None:
        return None if self.low is None else self.high - self.low


def spreads(ensemble: list[list[Claim]]) -> list[EnsembleValue]:
    """Every headline value and evidence value of every claim across the members."""
    out = []
    first = ensemble[0]
    for i, claim in enumerate(first):
        rows = [(v.name, [m[i].values[j] for m in ensemble]) for j, v in enumerate(claim.values)]
        counts = [len(m[i].evidence) for m in ensemble]
        if len(set(counts)) > 1:  # e.g. a different number of regulator switches
            out.append(
                EnsembleValue(
                    claim.id, "evidence rows", tuple(map(str, counts)), min(counts), max(counts)
                )
            )
            continue
        for r, e in enumerate(claim.evidence):
            rows += [
                (f"{e.label}: {v.name}", [m[i].evidence[r].values[j] for m in ensemble])
                for j, v in enumerate(e.values)
            ]
        for name, vals in rows:
            nums = [
                float(v.value)
                for v in vals
                if isinstance(v.value, (int, float)) and not isinstance(v.value, bool)
            ]
            out.append(
                EnsembleValue(
                    claim.id,
                    name,
                    tuple(v.number() for v in vals),
                    min(nums) if len(nums) == len(vals) else None,
                    max(nums) if len(nums) == len(vals) else None,
                )
            )
    return out
