"""Every claim prints the same on a roundoff ensemble: the experiments on the kernel from
initial ankle angles 1e-12 motor rad apart (what another x86-64 CPU's roundoff does to the
relay loop), and the README's claim table at its printed precision.

Slow (three kernel runs of all six experiments, a few minutes); the runs are cached under
``BIPED_ZMP_ENSEMBLE_CACHE`` when it is set.
"""

import os
from pathlib import Path

import pytest

from biped_zmp.experiments.roundoff import PERTURBATION_MOTOR_RAD, perturbed, run_ensemble, spreads
from biped_zmp.experiments.scenarios import load_scenario
from biped_zmp.report.claim_tables import claim_model_short
from biped_zmp.report.readme_claims import claims_markdown, readme_claims_block


@pytest.fixture(scope="module")
def ensemble(tmp_path_factory):
    cache = os.environ.get("BIPED_ZMP_ENSEMBLE_CACHE") or tmp_path_factory.mktemp("ensemble")
    return run_ensemble(3, out_dir=cache)


def test_perturbation_moves_only_the_initial_ankle_angle():
    sset = load_scenario("e2_platform_step")
    moved = perturbed(sset, 2 * PERTURBATION_MOTOR_RAD)
    for a, b in zip(sset.cases, moved.cases):
        assert b.initial_ankle_offset_motor_rad - a.initial_ankle_offset_motor_rad == (
            pytest.approx(2e-12, abs=1e-24)
        )
        assert b.disturbances == a.disturbances and b.name == a.name


@pytest.mark.slow
def test_slow_every_claim_prints_the_same_on_the_ensemble(ensemble):
    first = ensemble[0]
    for member in ensemble[1:]:
        assert [c.id for c in member] == [c.id for c in first]
        for a, b in zip(first, member):
            assert b.verdict == a.verdict, a.id
            assert claim_model_short(b) == claim_model_short(a), a.id  # values and reason


@pytest.mark.slow
def test_slow_evidence_moves_less_than_a_printed_unit(ensemble):
    """Evidence rows print to a resolution coarser than their spread; a row may still round
    across a boundary, so this holds each row's spread to its printed unit (a row that moved
    by more is ill-conditioned and must print fewer digits)."""
    for v in spreads(ensemble):
        if v.reproducible or v.spread is None:
            continue
        assert len(set(v.printed)) <= 2, v  # two neighbouring roundings at most


@pytest.mark.slow
def test_slow_readme_claim_table_is_what_the_ensemble_prints(ensemble):
    """The README's row of every claim the ensemble computes (E1-E6; the sec. 4 claims come
    from the single-support study, which the ensemble does not run)."""
    readme = Path(__file__).resolve().parents[1] / "README.md"
    readme_rows = {r.split("|")[1].strip(): r for r in _rows(readme_claims_block(readme))}
    for member in ensemble:
        table = claims_markdown({"claims": member, "calibration": "printed_ratio"})
        for row in _rows(table):
            assert readme_rows.get(row.split("|")[1].strip()) == row


def _rows(block: str) -> list:
    """The claim rows of a claims table (after its header and rule)."""
    return [r for r in block.splitlines() if r.startswith("| E")]
