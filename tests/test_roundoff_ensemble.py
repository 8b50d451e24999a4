"""Every claim prints the same on a roundoff ensemble: the experiments on the kernel from
initial ankle angles 1e-12 motor rad apart (what another x86-64 CPU's roundoff does to the
relay loop), the sec. 4 single-support study with its push started 1e-12 s apart, and the
README's claim table at its printed precision.

Slow (three kernel runs of all six experiments and of the single-support study, several
minutes); the experiments' runs are cached under ``BIPED_ZMP_ENSEMBLE_CACHE`` when it is set.
"""

import os
import warnings
from pathlib import Path

import pytest

from biped_zmp.experiments.claims_single_support import single_support_claims
from biped_zmp.experiments.impulse_study import PUSH_DURATIONS_S
from biped_zmp.experiments.push_replan_study import HELD_OUT_DURATIONS_S
from biped_zmp.experiments.roundoff import PERTURBATION_MOTOR_RAD, perturbed, run_ensemble, spreads
from biped_zmp.experiments.scenarios import load_scenario
from biped_zmp.pipeline.reduced_order import single_support_study
from biped_zmp.report.claim_tables import claim_model_short
from biped_zmp.report.readme_claims import claims_markdown, readme_claims_block
from biped_zmp.simulation.single_support import SingleSupportConfig, TrunkPush

MEMBERS = 3
#: The single-support study's step between members: the push's start time [s].  Its runs
#: start from the model's rest state, which no configuration field moves; a push 1e-12 s
#: later changes the force at every sample by at most pi F_peak / T_push x 1e-12 s (2e-9 N
#: on the shortest, 0.1 s push: 3e-11 of its peak), a different order of floating-point
#: operations' worth, in every run (both loops' bisections and the re-planning checks).
PUSH_START_STEP_S = 1e-12


def single_support_member(k: int) -> tuple:
    """Member ``k``'s impulse table and re-planning checks: the reproduction's study
    (:func:`~biped_zmp.pipeline.reduced_order.single_support_study`: every push duration, 2 %
    brackets, the LP bound, a check per quasi-static push and per held-out push) with the push
    started ``k`` steps later."""
    push = TrunkPush(start_time_s=TrunkPush().start_time_s + k * PUSH_START_STEP_S)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a grid/system_norm discrepancy note
        return single_support_study(base=SingleSupportConfig(push=push), jobs=2)


@pytest.fixture(scope="module")
def single_support_ensemble():
    return [single_support_member(k) for k in range(MEMBERS)]


@pytest.fixture(scope="module")
def ensemble(tmp_path_factory, single_support_ensemble):
    """Each member's claims: the experiments' (E1-E6), then sec. 4's (as the reproduction
    orders them)."""
    cache = os.environ.get("BIPED_ZMP_ENSEMBLE_CACHE") or tmp_path_factory.mktemp("ensemble")
    return [
        claims + single_support_claims(*study)
        for claims, study in zip(run_ensemble(MEMBERS, out_dir=cache), single_support_ensemble)
    ]


def test_perturbation_moves_only_the_initial_ankle_angle():
    sset = load_scenario("e2_platform_step")
    moved = perturbed(sset, 2 * PERTURBATION_MOTOR_RAD)
    for a, b in zip(sset.cases, moved.cases):
        assert b.initial_ankle_offset_motor_rad - a.initial_ankle_offset_motor_rad == (
            pytest.approx(2e-12, abs=1e-24)
        )
        assert b.disturbances == a.disturbances and b.name == a.name


@pytest.mark.slow
def test_slow_the_push_start_step_reaches_the_single_support_runs(single_support_ensemble):
    """The members' runs are not one run three times: their unrounded peak ZMPs differ
    (measured: 60 of member 1's 63 from member 0's, by up to 6e-9), so the printed agreement
    below is a test."""
    peaks = [
        [
            run.max_abs_true_zmp
            for row in rows
            for th in (row.open_loop, row.closed_loop)
            for run in th.runs
        ]
        + [c.peak_true_zmp for c in checks]
        for rows, checks in single_support_ensemble
    ]
    for member in peaks[1:]:
        assert len(member) != len(peaks[0]) or member != peaks[0]
    first = single_support_ensemble[0]
    # a check per quasi-static push of the table, then per held-out push
    assert [c.push_duration_s for c in first[1]] == [1.0, 4.0, *HELD_OUT_DURATIONS_S]
    assert [r.push_duration_s for r in first[0]] == list(PUSH_DURATIONS_S)


@pytest.mark.slow
def test_slow_every_claim_prints_the_same_on_the_ensemble(ensemble):
    first = ensemble[0]
    for member in ensemble[1:]:
        assert [c.id for c in member] == [c.id for c in first]
        assert {"S4.quasi_static_push", "S4.quasi_static_push_zmp_loop"} <= {c.id for c in member}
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
    """The README's claim table, whole (its verdict count and every row, E1-E6 and sec. 4),
    is what every member prints."""
    readme = Path(__file__).resolve().parents[1] / "README.md"
    block = readme_claims_block(readme)
    assert "| S4.quasi_static_push |" in block and "| S4.quasi_static_push_zmp_loop |" in block
    for member in ensemble:
        assert claims_markdown({"claims": member, "calibration": "printed_ratio"}) == block
