"""The Drake diagram as the plant side of the UDP loop: the prototype, its force-sensor
estimator and the disturbance sources, with a system that trades frames with the controller
process in place of the sliding-mode and outer loops (Caballero et al. 2004, secs. 8-10).

:class:`UdpControllerProxy` sends the sensor frame at every 0.9 ms update and holds the
answered voltages; :func:`run_drake_hil` builds the diagram, runs it with the cascade's fixed
RK3 step against the generated server and returns the log in the cascade's signal names.
"""

from __future__ import annotations

import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from biped_zmp.embedded.codegen import generate_module
from biped_zmp.embedded.frames import KIND_STEP, KIND_STOP, pack_sensor
from biped_zmp.embedded.hil import free_port, receive_command, reset_controller
from biped_zmp.embedded.numbers import controller_numbers
from biped_zmp.embedded.udp_server import build_server
from biped_zmp.model.disturbances import AnkleReferenceSource, FootLoadSource, PlatformMotionSource
from biped_zmp.model.prototype import add_prototype
from biped_zmp.model.sensors import ForceSensorParams
from biped_zmp.simulation.cascade import CascadeConfig, CascadeLog, outer_loop_controller
from biped_zmp.util.validation import check_positive, fail

__all__ = ["UdpControllerProxy", "DrakeHilRun", "run_drake_hil"]

#: How long the proxy waits for a command [s] (lock step).
_TIMEOUT_S = 5.0


class UdpControllerProxy(LeafSystem):
    """The controller process as a discrete Drake system (lock step).

    Inputs ``filtered_cell_forces`` (2), ``motor_state`` (4), ``ankle_reference`` (3); output
    ``motor_voltage_V`` (2), the voltages of the last answer, held over the sample.  Each
    answered command is kept in :attr:`commands` (sample, 11 values).
    """

    def __init__(self, sock, address, sample_period_s: float, zmp_reference: float):
        super().__init__()
        self._sock, self._address = sock, tuple(address)
        self._T = float(sample_period_s)
        self._zref = float(zmp_reference)
        self._cells = self.DeclareVectorInputPort("filtered_cell_forces", 2)
        self._motor = self.DeclareVectorInputPort("motor_state", 4)
        self._ankle = self.DeclareVectorInputPort("ankle_reference", 3)
        index = self.DeclareDiscreteState(BasicVector(np.zeros(2)))
        self.DeclareStateOutputPort("motor_voltage_V", index)
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, 0.0, self._update)
        self.commands: list = []
        self.round_trip_s: list = []
        self._frame = np.zeros(11)

    def _update(self, context, discrete_state):
        t = context.get_time()
        k = int(round(t / self._T))
        f = self._frame
        f[0] = t
        f[1:3] = self._cells.Eval(context)
        f[3:7] = self._motor.Eval(context)
        f[7:10] = self._ankle.Eval(context)
        f[10] = self._zref
        sent = time.perf_counter()
        self._sock.sendto(pack_sensor(KIND_STEP, k, f), self._address)
        got = receive_command(self._sock, k, sent + _TIMEOUT_S)
        if got is None:
            fail("UDP controller", f"a command for frame {k} within {_TIMEOUT_S} s", "none")
        self.round_trip_s.append(time.perf_counter() - sent)
        self.commands.append((k, got[2]))
        discrete_state.get_mutable_vector(0).SetFromVector(got[2][:2])


@dataclass
class DrakeHilRun:
    """The Drake plant closed through the UDP controller: the log (the cascade's signal names,
    one row per 0.9 ms sample) and the commands (rows: the command fields)."""

    log: CascadeLog
    commands: np.ndarray
    round_trip_us: np.ndarray  # per frame, send to receive [us]


def _diagram(config: CascadeConfig, sock, address):
    builder = DiagramBuilder()
    sensors = (
        ForceSensorParams(foot=config.prototype.foot) if config.sensors is None else config.sensors
    )
    if tuple(sensors.cell_gains) != (1.0, 1.0) or tuple(sensors.cell_offsets_N) != (0.0, 0.0):
        # The estimator's filtered_cell_forces are calibrated; the module calibrates itself.
        fail("ForceSensorParams", "unit gains and zero offsets on the Drake plant side",
             (sensors.cell_gains, sensors.cell_offsets_N))  # fmt: skip
    proto = add_prototype(
        builder,
        config.prototype,
        sensors,
        ankle_motor_rad=config.initial_ankle_motor_rad,
        trunk_motor_rad=config.initial_trunk_motor_rad,
    )
    plant, estimator, rest = proto.plant, proto.estimator, proto.rest
    T = config.inner_loop.sample_period_s
    proxy = builder.AddNamedSystem(
        "udp_controller", UdpControllerProxy(sock, address, T, config.zmp_reference)
    )
    platform = builder.AddSystem(PlatformMotionSource(config.platform_profiles))
    loads = builder.AddSystem(FootLoadSource(config.foot_loads))
    ankle = builder.AddSystem(
        AnkleReferenceSource(
            rest.ankle_motor_rad,
            config.ankle_amplitude_rad,
            config.ankle_frequency_hz,
            config.ankle_start_time_s,
        )
    )
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
    builder.Connect(zero.get_output_port(), estimator.get_force_noise_input_port())
    builder.Connect(platform.get_output_port(), plant.get_platform_motion_input_port())
    builder.Connect(loads.get_output_port(), plant.get_foot_loads_input_port())
    builder.Connect(proxy.GetOutputPort("motor_voltage_V"), plant.get_motor_voltage_input_port())
    builder.Connect(plant.GetOutputPort("motor_state"), proxy.GetInputPort("motor_state"))
    builder.Connect(
        estimator.GetOutputPort("filtered_cell_forces"), proxy.GetInputPort("filtered_cell_forces")
    )
    builder.Connect(ankle.get_output_port(), proxy.GetInputPort("ankle_reference"))
    logs = {
        "state": LogVectorOutput(plant.GetOutputPort("state"), builder, T),
        "true_zmp": LogVectorOutput(plant.GetOutputPort("true_zmp"), builder, T),
        "ankle_reference": LogVectorOutput(ankle.get_output_port(), builder, T),
    }
    return builder.Build(), plant, proxy, rest, logs, estimator


def run_drake_hil(config: CascadeConfig, duration_s: float, *, build_dir=None) -> DrakeHilRun:
    """Run ``config``'s Drake plant (fixed RK3 at the sample period, as the cascade) against
    the generated controller's UDP server for ``duration_s``, in lock step."""
    check_positive("duration_s", duration_s, unit="s")
    if config.force_noise_std_N > 0 or config.faults:
        fail("CascadeConfig", "no load-cell noise and no faults on the Drake plant side",
             (config.force_noise_std_N, len(config.faults)))  # fmt: skip
    module = generate_module(controller_numbers(config, "drake hil"))
    build = tempfile.mkdtemp(prefix="bzc_drake_") if build_dir is None else build_dir
    exe = build_server(module, build)
    address = ("127.0.0.1", free_port())
    server = subprocess.Popen([str(exe), str(address[1])], stdout=subprocess.PIPE, text=True)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    try:
        diagram, plant, proxy, rest, logs, estimator = _diagram(config, sock, address)
        reset_controller(sock, address, rest.trunk_motor_rad, tuple(rest.cell_forces_N))
        simulator = Simulator(diagram)
        context = simulator.get_mutable_context()
        plant.GetMyMutableContextFromRoot(context).SetContinuousState(rest.plant_state)
        T = config.inner_loop.sample_period_s
        ResetIntegratorFromFlags(simulator, "runge_kutta3", T)
        simulator.get_mutable_integrator().set_fixed_step_mode(True)
        simulator.Initialize()
        simulator.AdvanceTo(duration_s)
    finally:
        sock.sendto(pack_sensor(KIND_STOP, 0, np.zeros(11)), address)
        try:
            server.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
        sock.close()
    ctx = simulator.get_context()
    data = {n: lg.FindLog(ctx) for n, lg in logs.items()}
    t = data["state"].sample_times()
    commands = np.array([c for _, c in proxy.commands]).T
    n = min(t.size, commands.shape[1])
    # A row's voltages, set point and region: the previous sample's command (the cascade's
    # logging convention: a logger at t_k sees the state from before the update at t_k).
    prev = np.empty((commands.shape[0], n))
    prev[:, 1:] = commands[:, : n - 1]
    prev[:, 0] = 0.0
    prev[4, 0] = rest.trunk_motor_rad
    g0 = rest.trunk_motor_rad
    prev[10, 0] = outer_loop_controller(config, g0).initial_region(g0)
    signals = {
        "zmp": commands[7:8, :n],
        "contact_valid": commands[9:10, :n],
        "true_zmp": data["true_zmp"].data()[:, :n],
        "state": data["state"].data()[:, :n],
        "ankle_reference": data["ankle_reference"].data()[:, :n],
        "motor_voltage_V": prev[0:2],
        "sliding_variables": prev[2:4],
        "trunk_motor_reference": prev[4:7],
        "active_regulator": prev[10:11],
    }
    rtt = 1e6 * np.asarray(proxy.round_trip_s)
    return DrakeHilRun(CascadeLog(t=t[:n], signals=signals), commands[:, :n], rtt)
