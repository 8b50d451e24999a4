"""report.html and the cascade diagram SVG (biped_zmp.report.html_report, diagram_svg).

The rendering tests load the report of a small synthetic reproduction (no simulation, tiny
figures) and a short animation in headless Chromium at 1280 and 800 px.
"""

import os
import re
from pathlib import Path

import browser  # tests/browser.py: headless Chromium
import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure
from test_report_tables import sample_metrics, write_sample_figures

import biped_zmp.report.diagram_svg as ds
from biped_zmp.experiments import results as R
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.report.claim_tables import claim_list
from biped_zmp.report.diagram_svg import (
    GraphvizNotFound,
    describe_systems,
    diagram_svg,
    ensure_graphviz,
    hide_systems,
    inline_svg,
    write_graphviz,
)
from biped_zmp.report.figures import save_figure
from biped_zmp.report.html_report import (
    verdict_class,
    write_report_bundle,
    write_report_html,
)
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

FAKE_CLAIMS = R.to_json(
    [
        R.Claim(
            id="e1.settling",
            claim="The ZMP settles within 2 s after a 1 kg load step",
            paper_words='"in approximately 2 s" (sec. 8.1)',
            paper_value="2 s",
            reading="",
            values=(R.Value("settling", 1.73, "s"),),
            evidence=(R.Evidence("m1", "placed", (R.Value("settling", 1.73, "s"),), True),),
            verdict="pass",
            experiment="e1_load_steps",
        ),
        R.Claim(
            id="e1.peak",
            claim="Peak ZMP below 0.3 <with markup & ampersands>",
            paper_words='"always lower" (sec. 8.1)',
            paper_value="0.3",
            reading="",
            values=(R.Value("peak", 0.41),),
            evidence=(R.Evidence("m1", "placed", (R.Value("peak", 0.41),), False, "0.41 > 0.3"),),
            verdict="fail",
            experiment="e1_load_steps",
            notes=("the trunk structural mode adds overshoot",),
        ),
    ]
)


def _screenshot_dir(tmp_path_factory):
    d = os.environ.get("BIPED_ZMP_SCREENSHOT_DIR")
    if d:
        Path(d).mkdir(parents=True, exist_ok=True)
        return Path(d)
    return tmp_path_factory.mktemp("screenshots")


@pytest.mark.parametrize(
    "verdict, cls",
    [
        ("pass", "v-pass"),
        ("fail", "v-fail"),
        ("infeasible", "v-infeasible"),
        ("n/a", "v-other"),
    ],
)
def test_verdict_class(verdict, cls):
    assert verdict_class(verdict) == cls


def test_claim_list_reads_the_shapes_in_use():
    run_all_shape = {
        "experiments": {"e1_load_steps": {"claims": FAKE_CLAIMS}},
        "claims": FAKE_CLAIMS,
    }
    by_experiment = {"experiments": {"e1_load_steps": {"claims": FAKE_CLAIMS}}}
    for metrics in (run_all_shape, by_experiment):
        rows = claim_list(metrics)
        assert [r.id for r in rows] == ["e1.settling", "e1.peak"]
        assert {r.experiment for r in rows} == {"e1_load_steps"}
    assert len(claim_list(FAKE_CLAIMS)) == 2
    assert claim_list({"closed loop": {"peak_abs_zmp": 0.1}}) == []


def test_ensure_graphviz_explains_when_it_cannot_install(monkeypatch):
    monkeypatch.setattr(ds, "find_dot", lambda: None)
    with pytest.raises(GraphvizNotFound, match="apt-get install -y graphviz"):
        ensure_graphviz(install=False)


@pytest.fixture(scope="module")
def cascade_svg(tmp_path_factory):
    try:
        ensure_graphviz()
    except GraphvizNotFound as error:
        pytest.skip(str(error))
    path = tmp_path_factory.mktemp("diagram") / "cascade.svg"
    return diagram_svg(
        build_cascade_diagram().diagram, path, max_depth=1, title="biped_zmp cascade", hide="^log_"
    )


def test_diagram_svg_draws_the_cascade(cascade_svg):
    text = cascade_svg.read_text()
    assert "<svg" in text
    for name in (
        "biped_plant",
        "force_sensor_zmp_estimator",
        "zmp_hinf_controller",
        "sliding_mode_controller",
        "biped_zmp cascade",
    ):
        assert name in text
    assert "VectorLogSink" not in text  # the loggers are left out
    inline = inline_svg(text)
    assert inline.startswith("<svg") and "<?xml" not in inline


def test_hide_systems_drops_nodes_and_their_edges():
    cascade = build_cascade_diagram()
    dot = cascade.diagram.GetGraphvizString(max_depth=1)
    hidden = hide_systems(dot, "^log_")
    assert dot.count("VectorLogSink") == 1 and "VectorLogSink" not in hidden
    assert "log_signals_mux" in dot and "log_signals_mux" not in hidden
    # One edge per logged signal into the loggers' multiplexer, and its one into the sink.
    assert dot.count("->") - hidden.count("->") == len(cascade.loggers) + 1
    assert "name=biped_plant" in hidden


@pytest.fixture(scope="module")
def report(tmp_path_factory, cascade_svg):
    out = tmp_path_factory.mktemp("report")
    fig, ax = plt.subplots(figsize=(6, 3))
    t = np.linspace(0, 5, 200)
    ax.plot(t, 0.3 * np.exp(-t) * np.sin(4 * t), label="ZMP")
    ax.set_xlabel("time [s]")
    ax.legend()
    fig.savefig(out / "load_step.svg")
    fig.savefig(out / "load_step.png", dpi=80)
    ax.set_title("second figure")
    fig.savefig(out / "other.png", dpi=80)
    plt.close(fig)
    anim = out / "anim" / "load_step.html"
    anim.parent.mkdir()
    anim.write_text("<html><body>animation</body></html>")
    metrics = {
        "experiments": {
            "e1_load_steps": {
                "experiment": "E1",
                "paper_figure": "Fig. 21",
                "description": "Load steps on the foot.",
                "claims": FAKE_CLAIMS,
            }
        },
        "versions": {"drake": "1.51"},
        "model_fingerprint": "abc",
    }
    path = write_report_html(
        out,
        metrics,
        [out / "load_step.svg", out / "load_step.png", out / "other.png"],
        cascade_svg,
        {"E1 load step": anim},
    )
    return path


def test_report_content(report):
    text = report.read_text()
    assert report.name == "report.html"
    assert "The ZMP settles within 2 s" in text
    assert "&lt;with markup &amp; ampersands&gt;" in text  # escaped
    assert "v-pass" in text and "v-fail" in text
    assert text.count("<svg") == 1  # the diagram, inline; figures are <img>
    assert "<img src='load_step.svg'" in text and "<img src='load_step.png'" not in text
    assert "src='other.png'" in text  # PNG linked relative to the report
    assert "href='anim/load_step.html'" in text
    assert "Fig. 21" in text and "drake 1.51" in text
    assert "nowrap" not in text and "table-layout: fixed" in text
    # Self-contained: no scripts, no external resources.
    assert "<script" not in text
    assert not re.search(r"(src|href)\s*=\s*[\"']?https?:", text, re.I)
    assert not re.search(r"url\(\s*[\"']?https?:", text, re.I)


def test_report_renders_in_headless_chromium(report, tmp_path_factory):
    chromium, reason = browser.find_or_install_chromium()
    if chromium is None:
        pytest.skip(reason)
    png = _screenshot_dir(tmp_path_factory) / "report.png"
    result = browser.render(report, png, chromium=chromium, settle_s=0.5)
    assert result.errors == []
    assert result.external_requests == []
    assert not browser.is_blank(png), browser.image_stats(png)


def test_write_report_bundle(tmp_path):
    cascade = build_cascade_diagram(CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 0.2)]))
    log = cascade.simulate(0.5)
    lines = []
    written = write_report_bundle(
        tmp_path,
        {"experiments": {"e1": {"claims": FAKE_CLAIMS}}},
        logs={"E1 load step / closed": log},
        diagram=cascade.diagram,
        progress=lines.append,
    )
    text = written["report"].read_text()
    assert written["animations"]["E1 load step / closed"].name == "E1_load_step_closed.html"
    assert "href='animations/E1_load_step_closed.html'" in text
    assert ("diagram" in written) == ("<svg" in text)
    assert any("report.html" in line for line in lines)


def test_experiment_heading_names_the_paper_figure(tmp_path):
    metrics = {
        "experiments": {
            "e1_load_steps": {"experiment": "E1", "paper_figure": 21, "claims": FAKE_CLAIMS}
        }
    }
    text = write_report_html(tmp_path, metrics).read_text()
    assert "E1: load steps (Caballero et al. 2004, Fig. 21)" in text and "paper 21" not in text


@pytest.fixture(scope="module")
def sample_report(tmp_path_factory):
    """report.html of a small synthetic reproduction, with the diagram when Graphviz is there
    and one short animation."""
    out = tmp_path_factory.mktemp("sample_report")
    write_sample_figures(out)
    cascade = build_cascade_diagram(CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 0.1)]))
    logs = {"e1_load_steps_m1": cascade.simulate(0.3)}
    written = write_report_bundle(out, sample_metrics(), logs=logs, diagram=cascade.diagram)
    return written


def test_sample_report_puts_the_claims_first(sample_report):
    text = sample_report["report"].read_text()
    head = text.split("<h2 id='experiments'")[0]
    assert "<b>3 claims:</b>" in head and "1 infeasible" in head and "1 fail" in head
    assert "<table class='claims'>" in head and head.count("<tr>") == 4
    row = head.split("E1.<wbr>settling")[1].split("</tr>")[0]
    assert "events settled within 1-3 s 1 of 3; longest 3.09 s" in row
    assert "m2 placed: 3.09 s &gt; 3 s" in row
    assert "href='#fig-fig21_load_steps'" in row
    assert "href='animations/e1_load_steps_m1.html'>animation</a>" in row
    body = text.split("<h2 id='experiments'")[1]
    e1 = body.split("id='exp-e1_load_steps'")[1].split("id='exp-e3_platform_sinusoid'")[0]
    assert "<details id='details-e1_load_steps'><summary>Per-case details (2 cases, 4 events)" in e1
    assert "<caption>E1.settling: evidence</caption>" in e1
    assert "<th>settling [s]</th>" in e1 and "<td class='num'>not reached</td>" in e1
    e3 = body.split("id='exp-e3_platform_sinusoid'")[1].split("<h2")[0]
    assert "settling [s]" not in e3
    for section in (
        "frequency",
        "linearize",
        "identify",
        "nyquist",
        "small-gain",
        "reduction",
        "campaign",
        "model",
        "animations",
        "figures",
        "timing",
    ):
        assert f"id='{section}'" in text, section
    assert "<figcaption><b>E1: load steps</b> (cf. Caballero et al. 2004, Fig. 21)." in text
    assert "<i>Look for:</i>" in text
    for raw in ("None", "True", "False", "inside_eq10_band", "nowrap", "issue "):
        assert raw not in text, raw


@pytest.mark.parametrize("width", [1280, 800])
def test_report_fits_and_loads_in_headless_chromium(sample_report, width, tmp_path_factory):
    chromium, reason = browser.find_or_install_chromium()
    if chromium is None:
        pytest.skip(reason)
    shots = _screenshot_dir(tmp_path_factory)
    pages = [(sample_report["report"], "report")]
    pages += [(p, f"animation_{p.stem}") for p in sample_report["animations"].values()]
    for page, name in pages:
        png = shots / f"{name}_{width}.png"
        result = browser.render(
            page,
            png,
            chromium=chromium,
            settle_s=0.5 if name == "report" else 2.0,
            window_size=(width, 900),
            evaluate=browser.LAYOUT_JS,
        )
        assert result.errors == [], (name, result.errors)
        assert result.external_requests == [], (name, result.external_requests)
        assert browser.layout_problems(result.evaluated) == [], name
        assert not browser.is_blank(png), (name, browser.image_stats(png))
        if name == "report":
            figures = result.evaluated["images"]
            assert len(figures) == 7, figures  # every sample figure, once, SVG or PNG
            assert ("diagram" in sample_report) == bool(result.evaluated["svgs"])
            assert result.evaluated["firstTable"] < 900  # the claims on the first screen
        else:
            assert browser.drawn_canvases(result.evaluated) >= 1


def test_save_figure_writes_png_and_svg_and_closes(tmp_path):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    paths = save_figure(fig, tmp_path / "a", "line")
    assert [p.name for p in paths] == ["line.png", "line.svg"]
    assert all(p.stat().st_size > 1000 for p in paths)
    assert not plt.fignum_exists(fig.number)  # pyplot's figure is closed
    bare = Figure()
    bare.subplots().plot([0, 1])
    assert [p.suffix for p in save_figure(bare, tmp_path, "bare")] == [".png", ".svg"]
    assert not bare.axes  # a bare Figure is cleared


def test_describe_and_write_graphviz(tmp_path, monkeypatch):
    diagram = build_cascade_diagram().diagram
    lines = describe_systems(diagram)
    plant = next(line for line in lines if line.startswith("biped_plant"))
    assert "in: motor_voltage_V[2]" in plant and "load_cell_forces[2]" in plant
    monkeypatch.setattr(ds, "find_dot", lambda: None)  # without Graphviz: the DOT file only
    (dot,) = write_graphviz(diagram, tmp_path, "cascade", hide="^log_")
    assert dot.name == "cascade.dot" and "VectorLogSink" not in dot.read_text()
