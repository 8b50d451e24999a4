"""The kernel's plant, one 0.9 ms sample at a time, for a controller outside the kernel.

:func:`plant_inputs` takes the kernel's own arguments for a configuration; :class:`PlantSide`
reads the sensor frame at each sample (the load cells, the motor encoders, the ankle
reference) and advances the plant and the analog sensor filter over the sample with the
kernel's third-order Runge-Kutta step and the controller's command held, exactly as the
compiled loop does.  :func:`run_in_loop` closes the loop through any ``controller(frame)``
(the generated C in process, or over UDP) and logs what the kernel logs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from biped_zmp.simulation.cascade import CascadeConfig
from biped_zmp.simulation.kernel import NUMBA_CORE, KernelLog, kernel_inputs
from biped_zmp.simulation.kernel_sources import ankle_reference, foot_loads, platform_motion
from biped_zmp.simulation.monitors import RunOutcome
from biped_zmp.util.validation import check_positive, fail

__all__ = [
    "FRAME_FIELDS",
    "COMMAND_FIELDS",
    "PlantSide",
    "InLoopRun",
    "plant_inputs",
    "run_in_loop",
    "kernel_style_log",
]

#: The sensor frame the plant side sends each sample (doubles, in this order).
FRAME_FIELDS = (
    "t_s",
    "cell_rear_N",
    "cell_front_N",
    "gamma1_rad",
    "gamma2_rad",
    "gamma1_dot_rad_per_s",
    "gamma2_dot_rad_per_s",
    "ankle_ref_rad",
    "ankle_ref_rad_per_s",
    "ankle_ref_rad_per_s2",
    "zmp_reference",
)
#: The command the controller answers with (doubles, in this order).
COMMAND_FIELDS = (
    "u1_V",
    "u2_V",
    "phi1",
    "phi2",
    "trunk_ref_rad",
    "trunk_ref_rad_per_s",
    "trunk_ref_rad_per_s2",
    "zmp",
    "zmp_error",
    "contact_valid",
    "active_region",
)

# Not cached: these inline the kernel's cores, and numba would key a cache on this file's
# stamp only (a stale copy after a core changes); compiling them takes a few seconds.
_jit = numba.njit(cache=False)
_prototype = NUMBA_CORE.prototype
_sensor_rates = NUMBA_CORE.sensor_rates
# The kernel's disturbance and reference sources, compiled (its own functions).
_platform_motion = platform_motion
_foot_loads = foot_loads
_ankle_reference = ankle_reference


@_jit
def _seed(seed):
    np.random.seed(seed)


@_jit
def _stage(P, S, X, u1, u2, plat, ld, noise_rear, noise_front, out):
    # The kernel's derivative of plant + estimator (no load-cell faults).
    y = _prototype(P, X, (u1, u2), plat, ld, True)
    for i in range(8):
        out[i] = y[i]
    _sensor_rates(S, X[8:], y[10] + noise_rear, y[11] + noise_front, out[8:])
    return y


@_jit
def _sense(P, S, X, profiles, spline, loads, ankle, t, zmp_ref, raw, frame, row):
    """The frame at ``t`` (filter outputs, or the raw cells with ``raw``) and the plant's
    log columns (true ZMP, state, cells, platform, loads, ankle) into ``row``."""
    n = S.n
    plat = _platform_motion(profiles, spline, t)
    ld = _foot_loads(loads, t)
    ank = _ankle_reference(ankle, t)
    y = _prototype(P, X, (0.0, 0.0), plat, ld, True)  # cells and true ZMP: independent of u
    frame[0] = t
    if raw:
        frame[1], frame[2] = y[10], y[11]
    else:
        frame[1], frame[2] = S.c0 * X[8], S.c0 * X[8 + n]
    frame[3], frame[4], frame[5], frame[6] = X[0], X[1], X[4], X[5]
    frame[7], frame[8], frame[9] = ank[0], ank[1], ank[2]
    frame[10] = zmp_ref
    row[0] = y[14]
    for i in range(8):
        row[1 + i] = X[i]
    row[9], row[10] = y[10], y[11]
    row[11], row[12], row[13] = plat[0], plat[1], plat[2]
    row[14], row[15], row[16], row[17] = ld[0], ld[1], ld[2], ld[3]
    row[18], row[19], row[20] = ank[0], ank[1], ank[2]


@_jit
def _advance(P, S, X, u1, u2, profiles, spline, loads, t, T, noise_std, work):
    """X from t to t + T under (u1, u2) held: the kernel's RK3 step (its noise draws)."""
    k1, k2, k3, Xs = work[0], work[1], work[2], work[3]
    noise_rear, noise_front = 0.0, 0.0
    if noise_std > 0.0:
        noise_rear = noise_std * np.random.standard_normal()
        noise_front = noise_std * np.random.standard_normal()
    h = 0.5 * T
    h6 = T / 6
    plat = _platform_motion(profiles, spline, t)
    ld = _foot_loads(loads, t)
    _stage(P, S, X, u1, u2, plat, ld, noise_rear, noise_front, k1)
    plat = _platform_motion(profiles, spline, t + h)
    ld = _foot_loads(loads, t + h)
    for i in range(X.shape[0]):
        Xs[i] = X[i] + h * k1[i]
    _stage(P, S, Xs, u1, u2, plat, ld, noise_rear, noise_front, k2)
    plat = _platform_motion(profiles, spline, t + T)
    ld = _foot_loads(loads, t + T)
    for i in range(X.shape[0]):
        Xs[i] = X[i] + T * (2 * k2[i] - k1[i])
    _stage(P, S, Xs, u1, u2, plat, ld, noise_rear, noise_front, k3)
    for i in range(X.shape[0]):
        X[i] = X[i] + h6 * (k1[i] + 4 * k2[i] + k3[i])


def plant_inputs(config: CascadeConfig) -> dict:
    """The kernel's arguments for ``config`` (:func:`~biped_zmp.simulation.kernel.
    kernel_inputs`): the plant side and the generated controller start from the same
    numbers.  Load-cell faults are not run on this side (ValueError)."""
    if config.faults:
        fail("CascadeConfig.faults", "[] for the plant side (use the kernel)", config.faults)
    return kernel_inputs(config)


class PlantSide:
    """The kernel's plant for one configuration, sample by sample."""

    def __init__(self, config: CascadeConfig, *, raw_cells: bool = False):
        a = plant_inputs(config)
        self.inputs = a
        self.T = float(a["loop"][0])
        self.zmp_reference = float(a["loop"][3])
        self.raw_cells = bool(raw_cells)
        self.X = a["X0"].copy()
        self.work = np.empty((4, self.X.shape[0]))
        self.frame = np.zeros(len(FRAME_FIELDS))
        self.row = np.zeros(21)
        self.noise_std = float(a["noise_std"])
        if self.noise_std > 0.0:
            _seed(int(a["seed"]))
        n = a["S"].n
        #: The rest posture's filter outputs and trunk angle (bzc_reset's arguments).
        self.initial_cells_N = (float(a["S"].c0 * self.X[8]), float(a["S"].c0 * self.X[8 + n]))
        self.initial_trunk_motor_rad = float(a["trunk0"])
        self.initial_region = int(a["active0"])

    def sense(self, k: int) -> np.ndarray:
        """The sensor frame at sample ``k`` (and the plant's log row in :attr:`row`)."""
        a = self.inputs
        _sense(
            a["P"], a["S"], self.X, a["profiles"], a["spline"], a["loads"], a["ankle"],
            k * self.T, self.zmp_reference, self.raw_cells, self.frame, self.row,
        )  # fmt: skip
        return self.frame

    def advance(self, k: int, u1: float, u2: float) -> None:
        """Advance over sample ``k`` with the voltages held."""
        a = self.inputs
        _advance(
            a["P"], a["S"], self.X, float(u1), float(u2), a["profiles"], a["spline"],
            a["loads"], k * self.T, self.T, self.noise_std, self.work,
        )  # fmt: skip


@dataclass
class InLoopRun:
    """A closed loop through an outside controller: the log in the kernel's layout and the
    controller's command of every sample (rows: :data:`COMMAND_FIELDS`)."""

    log: KernelLog
    commands: np.ndarray  # (11, samples): the command computed at each sample
    frames: np.ndarray  # (11, samples): the frames sent


def run_in_loop(
    config: CascadeConfig, duration_s: float, controller, *, plant: PlantSide | None = None
) -> InLoopRun:
    """Close ``config``'s plant through ``controller(k, frame) -> command`` (11 values) for
    ``duration_s``; the log holds what the kernel logs at every sample (the set point and
    voltages of a row are those applied from that sample on, as the kernel's)."""
    check_positive("duration_s", duration_s, unit="s")
    plant = PlantSide(config) if plant is None else plant
    T = plant.T
    steps = int(math.floor(duration_s / T + 1e-9))
    frames = np.empty((len(FRAME_FIELDS), steps + 1))
    commands = np.empty((len(COMMAND_FIELDS), steps + 1))
    rows = np.empty((21, steps + 1))
    for k in range(steps + 1):
        frame = plant.sense(k)
        frames[:, k] = frame
        rows[:, k] = plant.row
        cmd = controller(k, frame)
        commands[:, k] = cmd
        if k < steps:
            plant.advance(k, cmd[0], cmd[1])
    return InLoopRun(kernel_style_log(plant, frames, commands, rows), commands, frames)


def kernel_style_log(plant: PlantSide, frames, commands, rows) -> KernelLog:
    """The kernel's log columns: a row's voltages, sliding variables, set point and region
    are the previous sample's command (the kernel logs before applying the update)."""
    n = frames.shape[1]
    prev = np.empty((11, n))
    prev[:, 1:] = commands[:, :-1]
    prev[:, 0] = 0.0
    prev[4, 0] = plant.initial_trunk_motor_rad
    prev[10, 0] = plant.initial_region
    s = {
        "zmp": commands[7:8],
        "true_zmp": rows[0:1],
        "state": rows[1:9],
        "motor_voltage_V": prev[0:2],
        "sliding_variables": prev[2:4],
        "trunk_motor_reference": prev[4:7],
        "active_regulator": prev[10:11],
        "contact_valid": commands[9:10],
        "load_cell_forces": rows[9:11],
        "platform_motion": rows[11:14],
        "foot_loads": rows[14:18],
        "ankle_reference": rows[18:21],
    }
    return KernelLog(t=frames[0].copy(), signals=s, outcome=RunOutcome("completed", frames[0, -1]))
