"""The reproduction's background lane gives what the calling process gives; the robustness
certificates computed in parts (eq. 10 first, the cover later) equal those computed at once;
mu's upper bound on the coarse grid finds the whole grid's peak; (slow) a one-process and a
two-process reproduction write the same numbers and verdicts."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from biped_zmp.design import certificates as ce
from biped_zmp.design import certificates_mu as cm
from biped_zmp.design import certificates_structure as cs
from biped_zmp.design import chain
from biped_zmp.paper import equations as pm
from biped_zmp.pipeline.background import Lane, claim, single_threaded_blas
from biped_zmp.pipeline.reproduce import reproduce, shared_drake_runs
from biped_zmp.pipeline.robustness import _portable, _read_pickle, _restored, _write_pickle


def _solve(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(30, 30)) + 30 * np.eye(30)
    return np.linalg.solve(a, rng.normal(size=30))


def _fails(_seed: int):
    raise RuntimeError("worker down")


def test_lane_gives_the_callers_bits_in_either_mode():
    with single_threaded_blas():
        serial, parallel = Lane(False), Lane(True)
        try:
            a = [serial.submit("solve", _solve, k) for k in range(3)]
            b = [parallel.submit("solve", _solve, k) for k in range(3)]
            for x, y in zip(a, b):
                assert np.array_equal(x.result(), y.result())
        finally:
            serial.close()
            parallel.close()


def test_a_failed_background_task_runs_in_the_caller(monkeypatch):
    lane = Lane(True)
    notes = []
    try:
        pending = lane.submit("fails", _fails, 1)
        # The fallback is the same call here: it raises again, after saying so.
        with pytest.raises(RuntimeError, match="worker down"):
            pending.result(notes.append)
    finally:
        lane.close()
    assert notes and "fails" in notes[0] and "running it here" in notes[0]


def test_each_piece_of_work_is_claimed_by_one_process_only(tmp_path):
    # Two processes ask in turn: the first asker of each name takes it.
    assert claim(tmp_path, "e4_combined")
    assert not claim(tmp_path, "e4_combined")
    assert claim(tmp_path, "e5_ankle_sinusoid")


def test_shared_drake_runs_skip_what_another_process_took(tmp_path):
    claims = tmp_path / "claims"
    claims.mkdir()
    assert claim(claims, "e2_platform_step")
    assert shared_drake_runs(("e2_platform_step",), str(tmp_path / "runs"), claims) == 0
    assert not (tmp_path / "runs").exists()  # nothing simulated, nothing cached


def test_step_pickle_is_reused_only_under_its_key(tmp_path):
    path = tmp_path / "certificates.pkl"
    _write_pickle(path, "k1", {"x": 1})
    assert _read_pickle(path, "k1") == {"x": 1}
    assert _read_pickle(path, "k2") is None
    path.write_bytes(b"not a pickle")
    assert _read_pickle(path, "k1") is None


def _one_region(name="eq16"):
    c = chain.paper_regulator(name)
    p = ce.default_schedules("eq16")[0]
    return ce.Schedule(name, (name,), (c,), (0.0,), (), (), p.travel_motor_rad)


def test_cover_added_later_equals_certifying_with_it():
    cover = 0.5 * pm.uncertainty_weight_wg()
    s = _one_region()
    at_once = ce.certify_schedule(s, cover=cover, lower_points=1)
    # As the background lane hands them over: pickled, the regulators as their matrices.
    handed = pickle.loads(pickle.dumps(_portable([ce.certify_schedule(s, lower_points=1)])))
    later = ce.with_cover(_restored(handed), cover)[0]
    assert later.regulators[0].cover == at_once.regulators[0].cover
    assert later.regulators[0].metrics() == at_once.regulators[0].metrics()


@pytest.mark.parametrize("regulator", ["eq16", "eq15"])
def test_coarse_upper_bound_finds_the_whole_grids_peak(regulator):
    st = cs.UncertaintyStructure(
        pm.uncertainty_weight_wg(),
        cs.smart_gain_range(0.0, 160.0),
        cs.delay_weight(cs.loop_delay_s()),
    )
    n = cs.loop_interconnection(chain.paper_regulator(regulator), st)
    nb = len(st.blocks)
    loops = (
        (n[:nb, :nb], st.blocks),
        (n, st.blocks + [cs.Block("performance", "full", 1, 2)]),
    )
    omega = cm.MU_GRID_RAD_S
    for sys, blocks in loops:
        whole = cm.mu_upper_bound(cm.frequency_samples(sys, omega), blocks)
        idx, upper = cm._upper_on_grid(
            lambda w, s=sys: cm.frequency_samples(s, w), blocks, omega, cm.UPPER_STRIDE, 0.9
        )
        assert idx.size < omega.size / 2
        # The same values where computed, and the grid's own maximum among them.
        assert np.array_equal(upper, whole[idx])
        assert idx[int(np.argmax(upper))] == int(np.argmax(whole))


def _numbers_and_verdicts(metrics, out_dir) -> str:
    """``metrics`` without timings (keys naming a wall or timing), paths made relative."""

    def strip(v):
        if isinstance(v, dict):
            return {k: strip(x) for k, x in v.items() if "wall" not in k and "timing" not in k}
        if isinstance(v, list):
            return [strip(x) for x in v]
        return v

    return json.dumps(strip(metrics), sort_keys=True).replace(str(out_dir), "OUT")


@pytest.mark.slow
def test_serial_and_parallel_reproduce_write_the_same_metrics(tmp_path):
    serial = reproduce(tmp_path / "a", jobs=1, quiet=True, animations=False)
    parallel = reproduce(tmp_path / "b", jobs=2, quiet=True, animations=False)
    assert _numbers_and_verdicts(serial, tmp_path / "a") == _numbers_and_verdicts(
        parallel, tmp_path / "b"
    )
    steps = json.loads((tmp_path / "b" / "steps.json").read_text())
    assert "robustness" in steps["done"] and "html report" in steps["done"]
