"""A run with a regulator of the caller's (``simulate --controller FILE``) goes through the
one run path and its cache: the closed loop is filed under the regulator's matrices, the open
loop is shared with the case's own runs."""

import control as ct

from biped_zmp.design.chain import paper_regulator
from biped_zmp.experiments import runs as X
from biped_zmp.experiments.scenarios import Scenario, ScenarioSet


def _short_set() -> ScenarioSet:
    case = Scenario(name="short", duration_s=0.05, open_loop_counterpart=True)
    return ScenarioSet(name="short_set", cases=[case])


def test_the_closed_loop_key_names_the_regulator_and_the_open_loop_is_shared():
    case = _short_set().cases[0]
    eq16 = paper_regulator("eq16")
    halved = ct.ss(eq16) * 0.5
    assert X.run_key(case, "closed", "f", regulator=eq16) != X.run_key(case, "closed", "f")
    assert X.run_key(case, "closed", "f", regulator=eq16) != X.run_key(
        case, "closed", "f", regulator=halved
    )
    assert X.run_key(case, "open", "f", regulator=eq16) == X.run_key(case, "open", "f")


def test_a_second_run_with_the_same_regulator_is_read_from_the_cache(tmp_path):
    regulator = ct.ss(paper_regulator("eq16")) * 0.5
    first = X.run_cases(_short_set(), tmp_path, regulator=regulator)
    again = X.run_cases(_short_set(), tmp_path, regulator=regulator)
    assert not any(r.cached for r in first.values())
    assert all(r.cached for r in again.values())
    # The case's own controller: a new closed loop, the cached open loop.
    own = X.run_cases(_short_set(), tmp_path)
    assert own[("short", "open")].cached and not own[("short", "closed")].cached
