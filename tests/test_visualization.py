"""The prototype's visualization model and its HTML animation (biped_zmp.report.visualization)."""

import os
import re
import time
from pathlib import Path

import browser  # tests/browser.py: headless Chromium
import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.multibody.plant import MultibodyPlant

from biped_zmp.model.disturbances import FootLoad
from biped_zmp.model.params import LinkParams, PrototypeParams
from biped_zmp.report.visualization import (
    LOAD_HOVER_M,
    PROTOTYPE_URDF_PATH,
    add_prototype,
    animate_log,
    joint_positions,
    prototype_urdf,
    smart_drawings,
)
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram


def _screenshot_dir(tmp_path_factory):
    """Where screenshots go: $BIPED_ZMP_SCREENSHOT_DIR if set (to look at them), else tmp."""
    d = os.environ.get("BIPED_ZMP_SCREENSHOT_DIR")
    if d:
        Path(d).mkdir(parents=True, exist_ok=True)
        return Path(d)
    return tmp_path_factory.mktemp("screenshots")


@pytest.fixture(scope="module")
def load_step_log():
    """A short closed-loop run: 1 kg placed at the foot front at 0.5 s, 2 s."""
    cfg = CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 0.5)])
    return build_cascade_diagram(cfg).simulate(2.0)


def _plant(params=None):
    plant = MultibodyPlant(time_step=0.0)
    add_prototype(plant, params)
    plant.Finalize()
    return plant


def test_shipped_urdf_is_the_generated_default():
    # `python -m biped_zmp.report.visualization --write-urdf` regenerates it.
    assert PROTOTYPE_URDF_PATH.read_text().endswith(prototype_urdf(PrototypeParams()))


def test_model_parses_with_the_expected_joints():
    plant = _plant()
    # platform, ankle, hip; 3 x 2 SMART bodies; 2 ZMP markers; 2 loads x 2 slides.
    assert plant.num_positions() == 15
    for body in (
        "pedestal",
        "platform",
        "foot",
        "leg",
        "trunk",
        "ankle_crank",
        "ankle_coupler",
        "ankle_rocker",
        "trunk_crank",
        "trunk_coupler",
        "trunk_rocker",
        "zmp_marker",
        "cop_marker",
        "load_1",
        "load_2",
    ):
        plant.GetBodyByName(body)


def test_other_geometry_generates_a_model():
    p = PrototypeParams().replace(trunk=LinkParams(3.0, 0.40, 0.05, 0.008))
    assert "0.4" in prototype_urdf(p)
    assert _plant(p).num_positions() == 15


@pytest.mark.parametrize("which", [0, 1])
def test_smart_drawing_follows_the_linkage_kinematics(which):
    p = PrototypeParams()
    drawing = smart_drawings(p)[which]
    link = drawing.linkage
    lo, hi = link.toggle_motor_angles
    gc = link.params.motor_angle_centre_rad
    sense = -1 if which == 0 else 1  # ankle rocker on the foot turns by -q1 in the leg frame
    rocker0 = drawing.joint_angles(gc)[2]
    for gamma in np.linspace(lo + 1.0, hi - 1.0, 41):
        O2, A, B, O4 = drawing.points(gamma)
        # Loop closure: the drawn bars have the linkage's lengths.
        assert_allclose(
            [np.linalg.norm(A - O2), np.linalg.norm(B - A), np.linalg.norm(B - O4)],
            [drawing.a, drawing.b, drawing.c],
            rtol=1e-12,
        )
        # The drawn rocker turns by the joint angle of smart.py (sense as placed).
        rocker = drawing.joint_angles(gamma)[2]
        assert_allclose(rocker - rocker0, sense * link.joint_angle(gamma), atol=1e-9)


def test_joint_positions_follow_the_log(load_step_log):
    p = PrototypeParams()
    plant = _plant()
    t, Q = joint_positions(load_step_log, p, plant)
    x = load_step_log["state"]

    def row(name):
        return Q[plant.GetJointByName(name).position_start()]

    assert_allclose(row("ankle"), x[2])
    assert_allclose(row("hip"), x[3])
    assert_allclose(row("platform_tilt"), load_step_log["platform_motion"][0])
    half, centre = 0.5 * p.foot.length_m, p.foot.centre_position_m
    assert_allclose(row("zmp_measured"), centre + half * load_step_log["zmp"][0])
    assert_allclose(row("zmp_true"), centre + half * load_step_log["true_zmp"][0])
    placed = load_step_log["foot_loads"][0] > 0
    assert placed.any() and not placed.all()
    assert_allclose(row("load_1_lift")[placed], 0.0)
    assert_allclose(row("load_1_lift")[~placed], LOAD_HOVER_M)
    assert_allclose(row("load_1_position"), 0.09)  # hovers over where it will be placed


def test_model_linkages_close_in_3d(load_step_log):
    """In the MultibodyPlant, each coupler's far end meets its rocker's tip at every frame."""
    p = PrototypeParams()
    plant = _plant()
    ctx = plant.CreateDefaultContext()
    t, Q = joint_positions(load_step_log, p, plant)
    drawings = smart_drawings(p)
    for k in range(0, t.size, 20):
        plant.SetPositions(ctx, Q[:, k])
        for name, d in zip(("ankle", "trunk"), drawings):
            coupler_end = plant.CalcPointsPositions(
                ctx,
                plant.GetFrameByName(f"{name}_coupler"),
                np.array([[d.b], [0], [0]]),
                plant.world_frame(),
            )[:, 0]
            rocker_end = plant.CalcPointsPositions(
                ctx,
                plant.GetFrameByName(f"{name}_rocker"),
                np.array([[d.c], [0], [0]]),
                plant.world_frame(),
            )[:, 0]
            assert_allclose(coupler_end[[0, 2]], rocker_end[[0, 2]], atol=1e-9)
        # The hip is where the leg length says, the trunk at the logged angle.
        hip = plant.CalcPointsPositions(
            ctx, plant.GetFrameByName("trunk"), np.zeros((3, 1)), plant.world_frame()
        )[:, 0]
        theta1 = load_step_log["platform_motion"][0, k] + load_step_log["state"][2, k]
        ankle = plant.CalcPointsPositions(
            ctx, plant.GetFrameByName("leg"), np.zeros((3, 1)), plant.world_frame()
        )[:, 0]
        # Positive link angle = backward lean: toward -x.
        assert_allclose(
            hip[[0, 2]] - ankle[[0, 2]],
            p.leg.length_m * np.array([-np.sin(theta1), np.cos(theta1)]),
            atol=1e-12,
        )


@pytest.fixture(scope="module")
def animation(load_step_log, tmp_path_factory):
    path = tmp_path_factory.mktemp("anim") / "load_step.html"
    t0 = time.perf_counter()
    animate_log(load_step_log, None, path)
    return path, time.perf_counter() - t0


def test_animation_is_a_small_self_contained_page(animation):
    path, wall = animation
    text = path.read_text()
    assert path.stat().st_size < 5e6
    assert wall < 30.0
    # Meshcat's recording of our bodies is in the page.
    assert "meshcat" in text.lower() and "animation" in text.lower()
    # No resource is loaded from elsewhere: no external scripts, styles or images.
    assert not re.search(r"<script[^>]+src\s*=", text, re.I)
    assert not re.search(r"<link[^>]+href\s*=\s*[\"']?https?:", text, re.I)
    assert not re.search(r"<(img|iframe)[^>]+src\s*=\s*[\"']?https?:", text, re.I)


def test_animate_log_rejects_bad_rates(load_step_log, tmp_path):
    with pytest.raises(ValueError, match="realtime_rate"):
        animate_log(load_step_log, None, tmp_path / "x.html", realtime_rate=0.0)


def test_animation_renders_in_headless_chromium(animation, tmp_path_factory):
    chromium, reason = browser.find_or_install_chromium()
    if chromium is None:
        pytest.skip(reason)
    path, _ = animation
    png = _screenshot_dir(tmp_path_factory) / "animation.png"
    result = browser.render(path, png, chromium=chromium, settle_s=2.0)
    assert result.errors == []
    assert result.external_requests == []
    stats = browser.image_stats(png)
    assert not browser.is_blank(png), stats
    # The robot is drawn: the picture holds its colours (the trunk's blue, the SMART red,
    # the support segment red), not only the background gradient and grid.
    assert stats["distinct_colours"] > 500, stats


def test_chromium_helper_reports_console_errors(tmp_path):
    chromium, reason = browser.find_or_install_chromium()
    if chromium is None:
        pytest.skip(reason)
    page = tmp_path / "bad.html"
    page.write_text(
        "<html><body><h1>x</h1><script>console.error('boom');"
        "undefinedFunction();</script></body></html>"
    )
    result = browser.render(page, tmp_path / "bad.png", chromium=chromium, settle_s=0.2)
    assert any("boom" in e for e in result.errors)
    assert any("undefinedFunction" in e for e in result.errors)
    png, errors = browser.screenshot(page, tmp_path / "bad_cli.png", chromium=chromium)
    assert png.exists() and any("Uncaught" in e for e in errors)


class _FakeLog:
    def __init__(self, t, signals):
        self.t, self.signals = t, signals

    def __getitem__(self, name):
        return self.signals[name]


def test_positive_tilt_puts_the_heel_down_and_positive_angles_lean_back():
    p = PrototypeParams()
    plant = _plant()
    ctx = plant.CreateDefaultContext()
    state = np.zeros((8, 2))
    state[0], state[1] = p.ankle_smart.motor_angle_centre_rad, p.trunk_smart.motor_angle_centre_rad
    state[2] = 0.1  # leg leans back relative to the foot
    log = _FakeLog(
        np.array([0.0, 1.0]),
        {"state": state, "platform_motion": np.array([[0.1, 0.1], [0, 0], [0, 0]])},
    )
    t, Q = joint_positions(log, p, plant)
    plant.SetPositions(ctx, Q[:, 0])
    foot = plant.GetFrameByName("foot")
    heel, toe = (
        plant.CalcPointsPositions(ctx, foot, np.array([[s], [0], [0.05]]), plant.world_frame())[
            :, 0
        ]
        for s in (p.foot.rear_edge_position_m, p.foot.front_edge_position_m)
    )
    assert heel[2] < toe[2]  # heel down
    hip = plant.CalcPointsPositions(
        ctx, plant.GetFrameByName("trunk"), np.zeros((3, 1)), plant.world_frame()
    )[:, 0]
    assert hip[0] < -0.05  # theta_1 = 0.2 rad backward: the hip is behind the ankle
