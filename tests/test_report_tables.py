"""The report's tables and texts from metrics.json (biped_zmp.report.report_tables) and the
figure captions (biped_zmp.report.figure_captions).

:func:`sample_metrics` and :func:`write_sample_figures` are a small synthetic reproduction,
shared with the HTML and Markdown report tests (no simulation runs).
"""

import copy
import dataclasses
import re

import matplotlib
import pytest

from biped_zmp.experiments import results as R
from biped_zmp.report import claim_tables as ct
from biped_zmp.report import experiment_tables as et
from biped_zmp.report import report_sections as rs
from biped_zmp.report import report_tables as rt
from biped_zmp.report.figure_captions import CAPTIONS, caption_for, report_figures

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _loop(margin, events, at_limit=0.0, switching=(), jumps=None):
    return R.LoopMetrics(
        margin=margin,
        amplitude=margin * 0.9,
        mean_deviation=1e-4,
        rms=0.01,
        events=tuple(events),
        sliding=R.SlidingMetrics(
            s_a=(20.0, 20.0),
            ankle=R.SlidingStats(0.02, 3, 0.0009, 21.0, 0.8),
            trunk=R.SlidingStats(0.07, 40, 0.0072, 185.0, 0.9),
        ),
        trunk_set_point=R.TrunkSetPoint(time_at_limit_s=at_limit),
        limits=R.LimitsHit(travel_fraction=at_limit / 10.0),
        switching=tuple(switching),
        set_point_jumps=jumps or R.SetPointJumps(),
    )


def _step(t, label, settling, peak, kind="load_placed"):
    return R.EventMetrics(
        time_s=t,
        kind=kind,
        label=label,
        band=0.002,
        settling_time_s=settling,
        peak_excursion=peak,
        window_s=(t, t + 4.0),
    )


def _v(name, value, unit="", **kw):
    return R.Value(name, value, unit, **kw)


def sample_claims():
    """Typed claims like those the experiments return."""
    settle = [
        R.Evidence("m1", "placed", (_v("settling into \u00b10.002", 1.41, "s"),), True),
        R.Evidence(
            "m1",
            "removed",
            (_v("settling into \u00b10.002", None, "s"),),
            False,
            "not settled into \u00b10.002",
        ),
        R.Evidence(
            "m2", "placed", (_v("settling into \u00b10.002", 3.09, "s"),), False, "3.09 s > 3 s"
        ),
    ]
    e1 = [
        R.Claim(
            id="E1.settling",
            claim="closed loop restores the reference ZMP after each mass is placed or removed, "
            "settling time within 1-3 s",
            paper_words='"restore the reference ZMP value in approximately 2 s" (sec. 8.1)',
            paper_value="about 2 s",
            reading="Read on the cases inside the reach.",
            values=(_v("events settled within 1-3 s", 1), _v("of", 3), _v("longest", 3.09, "s")),
            evidence=tuple(settle),
            verdict="fail",
            experiment="e1_load_steps",
            figures=("fig21_load_steps",),
            notes=("m1 removed: the trunk set point sits at its travel limit for 0.89 s",),
            cases=("m1", "m2"),
        ),
        R.Claim(
            id="E1.sliding",
            claim="the sliding surfaces phi_i = 0 attract the joint errors: |phi_i| <= s_a on "
            ">= 90 % of the samples after 0.5 s (Fig. 22)",
            paper_words='"it returns very quickly" (sec. 8.1, Fig. 22)',
            paper_value="errors attracted to phi = 0",
            reading="",
            values=(_v("inside the band at least", 0.93, "%", decimals=0),),
            evidence=(R.Evidence("m1", "ankle", (_v("inside", 0.98, "%", decimals=0),), True),),
            verdict="pass",
            experiment="e1_load_steps",
            figures=("fig22_phase_portraits",),
        ),
    ]
    e3 = [
        R.Claim(
            id="E3.mean_only",
            claim="closed loop rejects the mean only",
            paper_words='"only able to stabilize the mean changes" (sec. 8.3)',
            paper_value="mean rejected",
            reading="",
            values=(
                _v("mean open", -0.0859, decimals=4, signed=True),
                _v("closed", -0.0602, decimals=4, signed=True),
            ),
            evidence=(
                R.Evidence("level_mean", "", (_v("ratio", 0.7),), False, "ratio 0.70 > 0.65"),
            ),
            verdict="infeasible",
            experiment="e3_platform_sinusoid",
            bound=R.Bound("ZMP correction (static, toward heel)", 0.0859, 0.03),
            notes=("the open-loop mean exceeds the trunk's authority",),
            rescaled="rescaled: at the trunk's reach",
        ),
    ]
    return e1, e3


def sample_metrics() -> dict:
    """A metrics.json of the shape ``biped-zmp reproduce`` writes, small."""
    e1_claims, e3_claims = sample_claims()
    e1_cases = {}
    for case, settle in (("m1", (1.41, None)), ("m2", (2.9, 1.5))):
        closed = [
            _step(1.0, f"{case} placed", settle[0], 0.0169),
            _step(5.0, f"{case} removed", settle[1], 0.0170, "load_removed"),
        ]
        opened = [dataclasses.replace(e, peak_excursion=0.0165) for e in closed]
        e1_cases[case] = R.CaseMetrics(
            f"{case} kg on the foot.",
            {"closed": _loop(0.0171, closed, at_limit=0.89), "open": _loop(0.0165, opened)},
        )
    sine = R.EventMetrics(
        time_s=1.0,
        kind="platform_sinusoid",
        label="platform sinusoid 0.114 rad",
        periodic=True,
        peak_excursion=0.247,
    )
    e3_cases = {
        "level_mean": R.CaseMetrics(
            "sinusoid about level",
            {
                "closed": _loop(0.238, [sine]),
                "open": _loop(0.2, [dataclasses.replace(sine, peak_excursion=0.2)]),
            },
        )
    }
    experiments = {
        "e1_load_steps": R.ExperimentSummary(
            name="e1_load_steps",
            experiment="E1",
            paper_figure=21,
            title="E1: masses of 1, 2 kg (Caballero et al. 2004, Fig. 21)",
            description="Masses placed on the foot.",
            claims=tuple(e1_claims),
            cases=e1_cases,
            figures=(
                "/elsewhere/figures/fig21_load_steps.png",
                "/elsewhere/figures/fig21_load_steps.svg",
            ),
        ),
        "e3_platform_sinusoid": R.ExperimentSummary(
            name="e3_platform_sinusoid",
            experiment="E3",
            paper_figure=24,
            description="Platform sinusoid.",
            claims=tuple(e3_claims),
            cases=e3_cases,
        ),
    }
    return {
        "schema_version": R.SCHEMA_VERSION,
        "claims": R.to_json(e1_claims + e3_claims),
        "experiments": R.to_json(experiments),
        "frequency": {
            "linearize": {
                "calibration": {
                    "inside_eq10_band_0p1_30": True,
                    "max_deviation_over_weight": 0.4619,
                    "at_rad_s": 26.0,
                    "table": [{"omega_rad_s": 0.1}],
                },
                "loop": {
                    "controller": "eq16",
                    "continuous": {"gain_margin": 2.26, "stable": True},
                    "discrete": {"gain_margin": 2.25, "stable": True, "sample_period_s": 0.0009},
                },
            },
            "identify": {
                "nominal_fit": {
                    "c3": {"fit": 7.58, "eq9": 7.1, "relative_difference": 0.0676},
                    "a3 (s^3)": {
                        "fit": 86.2,
                        "eq9": 86.2,
                        "source": "eq9",
                        "relative_difference": 0.0,
                    },
                    "rigid fit before the poles (c3/a0, c0/a0, zero)": {
                        "fit": [1, 2, 3],
                        "eq9": [1, 2, 3],
                    },
                    "levy_fit_denominator": {"coefficients": [1.0, 2.0], "stable": False},
                },
                "families_bounded_by_eq10": True,
                "cover_relative_to_eq9": {
                    "info": {"order": 4, "stable": True, "minimum_phase": True},
                    "compare_eq10": {"cover_dc_gain": 0.22, "other_dc_gain": 0.6},
                },
            },
            "nyquist": {
                "members": {
                    "eq16": {
                        "A = 20 motor rad": {
                            "min_distance_to_minus_one": 0.546,
                            "at_rad_s": 2.7,
                            "small_gain_index": 0.43,
                            "index_at_rad_s": 30.0,
                        }
                    }
                },
                "eq15_vs_eq16_0p1_100": {
                    "max_gain_difference_dB": 0.348,
                    "median_relative_difference": 0.0326,
                    "max_phase_difference_deg": 11.4,
                },
            },
            "synthesize": {
                "small_gain": [
                    {
                        "controller": "eq16",
                        "plant": "eq9 / W_G eq10",
                        "weight": "eq9 / W_G eq10",
                        "peak": 2.436,
                        "peak_frequency_rad_s": 31.76,
                        "passes": False,
                    },
                    {
                        "controller": "ours_reduced",
                        "plant": "identified nominal / W_G cover",
                        "weight": "identified nominal / W_G cover",
                        "peak": 0.532,
                        "peak_frequency_rad_s": 62.2,
                        "passes": True,
                    },
                ],
                "design": {"gamma_optimal": 2.574, "reduced_order": 6},
            },
        },
        "reduction": {
            "rows": {
                "eq15": {
                    "hankel_singular_values": [1.0, 0.888],
                    "error_bound": 0.0161,
                    "reduced_poles": [[-100.46, -100.55], [-100.46, 100.55], [-2.9, 0.0]],
                    "max_db_gap_to_full_0.1_30": 0.131,
                },
                "eq16": {"poles": [[0.0, 0.0], [-2.94, 0.0]], "max_db_gap_to_eq15_0.1_30": 0.348},
            },
            "table": "== eq15\n  error_bound: 0.01615",
        },
        "campaign": {
            "spec": {
                "scenarios": ["E1", "E3"],
                "n_samples": 20,
                "seed": 7,
                "ranges": {"mass_rel": 0.1, "backlash_max_rad": 0.002, "force_noise_max_N": 0.0},
            },
            "scenarios": {
                "E1": {
                    "label": "e1_load_steps:m1",
                    "n_runs": 20,
                    "fraction_stable": 1.0,
                    "falls": 0,
                    "numerical_failures": 0,
                    "settling_time_s": {"p05": 0.80, "median": 0.89, "p95": 0.95},
                    "margin": {"median": 0.0345, "p95": 0.0373, "max": 0.0381},
                },
                "E3": {
                    "label": "e3_platform_sinusoid:level_mean",
                    "n_runs": 20,
                    "fraction_stable": 0.95,
                    "falls": 1,
                    "numerical_failures": 0,
                    "settling_time_s": {"p05": 2.48, "median": 2.49, "p95": 2.51},
                    "margin": {"median": 0.24, "p95": 0.26, "max": 0.28},
                },
            },
            "small_gain": {
                "test": {
                    "controller": "eq16",
                    "plant": "eq9",
                    "weight": "eq10",
                    "peak": 2.436,
                    "peak_frequency_rad_s": 31.76,
                    "passes": False,
                },
                "fraction_index_below_1": 0.615,
            },
        },
        "experiment_falls": 0,
        "versions": {"drake": "1.51"},
        "model_fingerprint": "abc123",
        "timing_s": {"experiments": 12.5, "total": 20.0},
    }


def write_sample_figures(out_dir) -> list:
    """Tiny PNG and SVG figures where a reproduction puts them."""
    written = []
    for rel in (
        "figures/fig21_load_steps",
        "figures/fig22_phase_portraits",
        "frequency/identify/fig15_uncertainty_cover",
        "frequency/identify/identification_quality",
        "campaign/campaign_summary",
        "figures/fig01_smart_transmission",
        "figures/unlisted_extra",
    ):
        path = out_dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots(figsize=(3, 1.6))
        ax.plot([0, 1, 2], [0, 1, 0.5])
        ax.set_title(path.name, fontsize=7)
        for suffix in (".png", ".svg"):
            fig.savefig(path.with_suffix(suffix), dpi=50)
            written.append(path.with_suffix(suffix))
        plt.close(fig)
    return written


# --- formatting ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "value, text",
    [
        (None, rt.DASH),
        (True, "yes"),
        (False, "no"),
        (3, "3"),
        (0.01702, "0.0170"),
        (2.0, "2.00"),
        (1186000.0, "1.19e6"),
        (6.397e-06, "6.40e-6"),
        ("inf", "\u221e"),
        (float("nan"), rt.DASH),
        ([0.5, None], f"0.500, {rt.DASH}"),
        ("a -> b", "a \u2192 b"),
    ],
)
def test_fmt(value, text):
    assert rt.fmt(value) == text


def test_fmt_roots_joins_conjugates():
    assert (
        rt.fmt_roots([[-100.46, -100.55], [-100.46, 100.55], [-2.9, 0.0], [0.0, 0.0]])
        == "-100 \u00b1 101j, -2.90, 0"
    )
    assert rt.fmt_roots(None) == rt.DASH


def test_labels_name_keys_with_units():
    assert rt.label("max_gain_difference_dB_0p1_10") == (
        "largest gain difference to eq. 9, 0.1-10 rad/s [dB]"
    )
    assert rt.label("some_new_frequency_rad_s") == "some new frequency [rad/s]"
    assert rt.label("cover_eq10_0p5") == "cover eq. 10 0.5"


# --- claims -------------------------------------------------------------------------------------


def test_verdict_counts_in_the_verdict_vocabulary():
    counts = ct.verdict_counts(sample_metrics()["claims"])
    assert counts == [("pass", 1), ("fail", 1), ("infeasible", 1)]
    with pytest.raises(ValueError, match="verdict 'not judged' is outside the allowed range"):
        dataclasses.replace(sample_claims()[0][0], verdict="not judged")


def test_claims_render_their_fields():
    claims = ct.claim_list(sample_metrics())
    settling, sliding, mean = claims
    assert ct.claim_short(mean) == "closed loop rejects the mean only"
    assert ct.paper_value(settling) == "about 2 s"
    # The values and, where the claim does not pass, the reason, from the evidence rows:
    assert ct.claim_model_short(settling) == (
        "events settled within 1-3 s 1 of 3; longest 3.09 s \u2014 fails: m1 removed: not "
        "settled into \u00b10.002; m2 placed: 3.09 s > 3 s"
    )
    assert ct.claim_model_short(sliding) == "inside the band at least 93\u00a0%"
    assert ct.claim_model_short(mean).startswith(
        "[rescaled: at the trunk's reach] mean open -0.0859"
    )
    assert (
        "infeasible: ZMP correction (static, toward heel): needs more than 0.08, at most 0.03 available"
        in (ct.claim_model_short(mean))
    )


def test_claim_reading_and_notes_from_the_fields():
    claims = ct.claim_list(sample_metrics())
    assert ct.claim_reading(claims[0]) == (
        "M1 removed: the trunk set point sits at its travel limit for 0.89 s."
    )
    assert ct.claim_reading(claims[1]) == ""
    assert ct.note_parts(claims[2])[0].startswith(
        "ZMP correction (static, toward heel): needs more than 0.08"
    )


def test_claim_figures_are_the_claims_figure_ids():
    claims = ct.claim_list(sample_metrics())
    stems = ["fig21_load_steps", "fig22_phase_portraits"]
    assert ct.claim_figure_stems(claims[1], None, stems) == ["fig22_phase_portraits"]
    assert ct.claim_figure_stems(claims[0], None, stems) == ["fig21_load_steps"]
    assert ct.claim_figure_stems(claims[0], None, []) == []


def test_evidence_table_has_a_row_per_case_and_the_why():
    settling = ct.claim_list(sample_metrics())[0]
    t = ct.evidence_table(settling)
    assert t.columns == ["case", "item", "settling into \u00b10.002", "status", "why"]
    assert t.rows[2] == ["m2", "placed", "3.09 s", "misses", "3.09 s > 3 s"]
    assert t.rows[1][2] == "not reached"


def test_evidence_table_prints_a_row_not_judged_by_its_status():
    """ok None rows print what they are (untested, infeasible) from the row's status, a row
    with no status "reported"; a judged row cannot carry an unjudged status."""
    v = (R.Value("v", 1.0),)
    rows = (
        R.Evidence("a", "x", v, None, "untested: at the rail", "untested"),
        R.Evidence("b", "x", v, None, "infeasible: beyond the reach", "infeasible"),
        R.Evidence("c", "x", v, None, "beside the claim"),
        R.Evidence("d", "x", v, True),
    )
    claim = R.Claim("X.y", "c", '"w"', "p", "r", v, rows, "pass")
    t = ct.evidence_table(claim)
    assert [r[-2] for r in t.rows] == ["untested", "infeasible", "reported", "meets"]
    back = R.claims_from_json(R.to_json([claim]))[0]
    assert [e.status for e in back.evidence] == ["untested", "infeasible", "reported", "meets"]
    with pytest.raises(ValueError, match="status 'untested' with ok = True"):
        R.Evidence("e", "x", v, True, "", "untested")
    with pytest.raises(ValueError, match="status 'passed'"):
        R.Evidence("e", "x", v, None, "", "passed")


def test_metrics_json_round_trips_typed():
    m = sample_metrics()
    back = et.as_summary(m["experiments"]["e1_load_steps"])
    assert R.to_json(back) == m["experiments"]["e1_load_steps"]
    assert R.claims_from_json(m["claims"])[0].reason.startswith("fails: m1 removed")
    with pytest.raises(ValueError, match="older metrics.json layout"):
        R.claims_from_json([{"id": "E1.x", "model": "text"}])


# --- experiment tables ----------------------------------------------------------------------------


def _all_cells(tables):
    return [c for t in tables for c in t.columns + [x for row in t.rows for x in row]]


def test_experiment_tables_have_real_columns():
    m = sample_metrics()
    tables = {
        t.title.split(" (")[0]: t for t in et.experiment_tables(m["experiments"]["e1_load_steps"])
    }
    assert set(tables) == {"Cases", "Events", "Sliding-mode inner loop"}
    events = tables["Events"]
    assert events.columns == [
        "case",
        "event",
        "at [s]",
        "settling [s]",
        "band [norm.]",
        "peak closed [norm.]",
        "peak open [norm.]",
    ]
    assert events.rows[1] == [
        "m1",
        "m1 removed",
        "5.00",
        rt.NOT_REACHED,
        "\u00b10.0020",
        "0.0170",
        "0.0165",
    ]
    assert "s_a = 20.0 motor rad/s" in tables["Sliding-mode inner loop"].title
    assert "limits hit (closed loop)" in tables["Cases"].columns
    assert "trunk travel limit 8.9 % of the time" in tables["Cases"].rows[0][-1]


def test_no_settling_time_for_a_sinusoid():
    e3 = sample_metrics()["experiments"]["e3_platform_sinusoid"]
    cells = _all_cells(et.experiment_tables(e3))
    assert not any("settling" in c for c in cells)
    assert "amplitude closed / open [norm.]" in cells
    camp = rs.campaign_table(sample_metrics())
    assert camp.rows[1][6] == rt.DASH and camp.rows[0][6] == "0.800 / 0.890 / 0.950"


def test_tables_have_no_raw_keys_reprs_or_none():
    m = sample_metrics()
    tables = [
        rs.calibration_table(m["frequency"]),
        rs.loop_margin_table(m["frequency"]),
        rs.identification_table(m["frequency"]),
        rs.nominal_fit_table(m["frequency"]),
        rs.cover_table(m["frequency"]),
        rs.nyquist_table(m["frequency"]),
        rs.small_gain_table(m["frequency"]),
        rs.design_table(m["frequency"]),
        rs.reduction_table(m),
        rs.campaign_table(m),
        rs.timing_table(m),
    ]
    tables += [t for e in m["experiments"].values() for t in et.experiment_tables(e)]
    assert all(t is not None for t in tables)
    text = " ".join(_all_cells(tables) + [t.title for t in tables])
    for raw in (
        "inside_eq10_band_0p1_30",
        "max_deviation_over_weight",
        "eq9 /",
        "_rad_s",
        "levy",
        "sample_period",
    ):
        assert raw not in text, raw
    for python_repr in (
        r"\bNone\b",
        r"\bTrue\b",
        r"\bFalse\b",
        r"\bnan\b",
        r"\[-?\d",
        r"\['",
        r"\{",
    ):
        assert not re.search(python_repr, text), python_repr
    small_gain = rs.small_gain_table(m["frequency"])
    assert small_gain.rows[0][:3] == ["eq. 16 (printed, reduced)", "eq. 9", "eq. 10"]
    assert small_gain.rows[1][1:3] == ["identified nominal", "fitted cover"]
    assert ["sample period [ms]", rt.DASH, "0.900"] in rs.loop_margin_table(m["frequency"]).rows


def test_missing_parts_give_no_table():
    for build in (
        rs.calibration_table,
        rs.nominal_fit_table,
        rs.small_gain_table,
        rs.nyquist_table,
        rs.cover_table,
    ):
        assert build({}) is None and build(None) is None
    assert rs.reduction_table({}) is None and rs.campaign_table({}) is None
    assert et.experiment_tables({}) == [] and rs.campaign_text({}) == ""


def test_campaign_texts():
    m = sample_metrics()
    assert rs.campaign_text(m) == (
        "20 prototypes sampled (seed 7): masses \u00b110\u00a0%, "
        "backlash up to 2 mrad, no force-sensor noise; each runs E1, "
        "E3 in closed loop."
    )
    assert "61.5" in rs.campaign_small_gain_text(m)
    broken = copy.deepcopy(m)
    broken["campaign"]["scenarios"]["E1"]["settling_time_s"] = None
    assert rs.campaign_table(broken).rows[0][6] == rt.DASH


# --- figures --------------------------------------------------------------------------------------


def test_every_caption_says_what_it_shows_and_what_to_look_for():
    for stem, cap in CAPTIONS.items():
        assert cap.shows and cap.look_for and cap.title, stem
        assert not re.search(r"issue \d|item \d|PAPER\.md", cap.text())
    assert caption_for("out/figures/fig21_load_steps.svg").paper == "Fig. 21"
    assert caption_for("fig30_new_thing").paper == "Fig. 30"
    assert caption_for("fig30_new_thing").title == "New thing"


def test_report_figures_relocate_listed_paths(tmp_path):
    write_sample_figures(tmp_path)
    (tmp_path / "cascade.svg").write_text("<svg/>")
    (tmp_path / "animations").mkdir()
    (tmp_path / "animations" / "still.png").write_bytes(b"")
    figs = {f.stem: f for f in report_figures(tmp_path, sample_metrics())}
    assert "cascade" not in figs and "still" not in figs
    f21 = figs["fig21_load_steps"]
    assert f21.path == tmp_path / "figures" / "fig21_load_steps.svg"  # found here, not /elsewhere
    assert f21.png == tmp_path / "figures" / "fig21_load_steps.png"
    assert f21.section == "e1_load_steps" and f21.anchor == "fig-fig21_load_steps"
    assert figs["fig15_uncertainty_cover"].section == "identify"
    assert figs["identification_quality"].caption.diagnostic
    assert figs["unlisted_extra"].section == "other"


def test_switching_table_from_the_switch_data():
    closed = _loop(
        0.03,
        [],
        switching=[R.SwitchEvent(1.53, 10, 1, 0), R.SwitchEvent(6.33, 20, 0, 1)],
        jumps=R.SetPointJumps(
            position=(R.SetPointJump(1.53, ratio=0.94),),
            speed=(R.SetPointJump(1.53, ratio=2.02), R.SetPointJump(6.33, ratio=67.7)),
        ),
    )
    entry = R.ExperimentSummary(cases={"scheduled": R.CaseMetrics(loops={"closed": closed})})
    (table,) = [t for t in et.experiment_tables(entry) if t.title == "Regulator switches"]
    assert table.rows[0] == [
        "scheduled",
        "1.53",
        "end (C_red_E) \u2192 centre (C_red_C)",
        "0.94",
        "2.0",
    ]
    assert table.rows[1][3:] == [rt.DASH, "68"]


def test_bound_text_takes_more_digits_where_one_prints_both_sides_alike():
    # The single-support push bound: 127.3 N s needed against 210.2 available; at one
    # digit both would print 200.
    b = R.Bound("impulse over 4 s", needed=127.3, available=210.2, unit="N s")
    assert b.text() == "impulse over 4 s: needs at most 130 N s, more than 210 N s available"
    # One digit where it separates the sides (the E3-style bound above).
    assert R.Bound("ZMP", needed=0.0859, available=0.0345).text() == (
        "ZMP: needs more than 0.08, at most 0.04 available"
    )
