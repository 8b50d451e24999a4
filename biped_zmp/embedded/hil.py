"""Hardware in the loop, simulated: the kernel's plant in this process, the compiled
controller in another (:mod:`biped_zmp.embedded.udp_server`), sensor and command frames over
UDP on localhost at the 0.9 ms period (:mod:`biped_zmp.embedded.frames`).

:func:`run_hil` paces the plant in real time (or in lock step, waiting for every command),
measures each frame's round trip and the missed deadlines (a command not back before the next
sample: the plant keeps the last voltages, as the amplifier holds them), and can drop or delay
one frame (:data:`FAULTS`).
"""

from __future__ import annotations

import dataclasses
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass, field

import numpy as np

from biped_zmp.embedded.codegen import generate_module
from biped_zmp.embedded.frames import (
    KIND_RESET,
    KIND_STEP,
    KIND_STOP,
    RESET_SEQ,
    STATUS_CAUGHT_UP,
    pack_sensor,
    unpack_command,
)
from biped_zmp.embedded.numbers import controller_numbers
from biped_zmp.embedded.plant_side import COMMAND_FIELDS, InLoopRun, PlantSide, kernel_style_log
from biped_zmp.embedded.udp_server import build_server
from biped_zmp.util.validation import check_choice, check_positive, fail

__all__ = ["FAULTS", "HilRun", "free_port", "receive_command", "reset_controller", "run_hil"]

#: One frame ``"dropped"`` (never sent: the controller catches up on the next one) or
#: ``"late"`` (sent one period late: its command misses the deadline and is discarded).
FAULTS = (None, "dropped", "late")
#: How long lock step waits for a command before it gives up [s].
_LOCKSTEP_TIMEOUT_S = 5.0


@dataclass
class HilRun:
    """One run through the UDP controller."""

    run: InLoopRun
    realtime: bool
    round_trip_us: np.ndarray  # per answered frame, send to receive [us]
    missed_deadlines: int  # samples whose command was not back before the next sample
    missed_samples: list = field(default_factory=list)
    caught_up_frames: int = 0  # commands that report a catch-up of missed samples
    fault: str | None = None
    fault_sample: int | None = None
    late_frames: int = 0  # lock step: commands back after the period (applied anyway)
    send_lag_us: np.ndarray = field(default_factory=lambda: np.zeros(0))  # real time: send
    # time after the frame's sample instant (the plant process's own scheduling) [us]

    def round_trip_summary(self) -> dict:
        """Median, 99th percentile and largest round trip [us]."""
        r = self.round_trip_us
        return {
            "median_us": float(np.median(r)),
            "p99_us": float(np.percentile(r, 99)),
            "max_us": float(np.max(r)),
            "frames": int(r.size),
        }


def free_port() -> int:
    """A free UDP port on localhost (for the controller server)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def receive_command(sock, seq: int, deadline: float):
    """The command of frame ``seq`` if it arrives before ``deadline`` (perf_counter), else
    None; stale commands are discarded."""
    while True:
        left = deadline - time.perf_counter()
        if left <= 0:
            return None
        sock.settimeout(left)
        try:
            data = sock.recv(256)
        except TimeoutError:
            return None
        got = unpack_command(data)
        if got is not None and got[0] == seq:
            return got


def _drain(sock) -> None:
    """Discard what is queued (the answers to repeated reset frames)."""
    time.sleep(0.05)
    sock.setblocking(False)
    try:
        while True:
            sock.recv(256)
    except BlockingIOError:
        pass
    finally:
        sock.setblocking(True)


def _wait_until(t: float) -> None:
    # Sleep the coarse part, spin the last 200 us (sleep overshoots by ~60 us on Linux).
    while True:
        left = t - time.perf_counter()
        if left <= 0:
            return
        if left > 3e-4:
            time.sleep(left - 2e-4)


def run_hil(
    config,
    duration_s: float,
    *,
    realtime: bool = True,
    fault: str | None = None,
    fault_time_s: float = 2.0,
    float32: bool = False,
    build_dir=None,
    address: tuple | None = None,
) -> HilRun:
    """Run ``config``'s plant against its generated controller over UDP for ``duration_s``.

    ``realtime``: send frame k at k T of the wall clock and wait for its command until
    (k + 1) T; else lock step (wait for every command; one arriving after the period counts
    as late but is applied, so the loop is the in-process one).  ``fault`` at the sample of
    ``fault_time_s``: ``"dropped"`` or ``"late"`` (:data:`FAULTS`).  ``address``: a
    controller already listening there (a target speaking the frames); else the generated
    module is built and started as a local server.
    """
    check_positive("duration_s", duration_s, unit="s")
    check_choice("fault", fault, FAULTS)
    config = dataclasses.replace(config, log_period_s=config.inner_loop.sample_period_s)
    plant = PlantSide(config)
    T = plant.T
    steps = int(np.floor(duration_s / T + 1e-9))
    fault_k = int(round(fault_time_s / T)) if fault else None
    if fault and not 0 < fault_k < steps:
        fail("fault_time_s", f"inside the run (0, {duration_s}) s", fault_time_s)
    server = None
    if address is None:
        module = generate_module(controller_numbers(config, "hil"), float32=float32)
        build = tempfile.mkdtemp(prefix="bzc_hil_") if build_dir is None else build_dir
        exe = build_server(module, build)
        address = ("127.0.0.1", free_port())
        server = subprocess.Popen([str(exe), str(address[1])], stdout=subprocess.PIPE, text=True)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("0.0.0.0" if address[0] != "127.0.0.1" else "127.0.0.1", 0))
    try:
        return _loop(plant, sock, tuple(address), steps, realtime, fault, fault_k)
    finally:
        if server is not None:
            sock.sendto(pack_sensor(KIND_STOP, 0, np.zeros(11)), tuple(address))
            try:
                server.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()
        sock.close()


def reset_controller(sock, addr, trunk_motor_rad: float, cells_N) -> None:
    """Send the reset frame (trunk set point, cells at rest) until the controller answers."""
    frame = np.zeros(11)
    frame[1], frame[2] = cells_N
    frame[4] = trunk_motor_rad
    for _ in range(50):  # the server may still be starting
        sock.sendto(pack_sensor(KIND_RESET, RESET_SEQ, frame), addr)
        if receive_command(sock, RESET_SEQ, time.perf_counter() + 0.1) is not None:
            _drain(sock)
            return
    fail("UDP controller", "an answer to the reset frame within 5 s", "none")


def _loop(plant, sock, addr, steps, realtime, fault, fault_k) -> HilRun:
    T = plant.T
    reset_controller(sock, addr, plant.initial_trunk_motor_rad, plant.initial_cells_N)
    n = steps + 1
    frames = np.empty((11, n))
    commands = np.empty((len(COMMAND_FIELDS), n))
    rows = np.empty((21, n))
    held = np.zeros(len(COMMAND_FIELDS))
    held[4] = plant.initial_trunk_motor_rad
    held[10] = plant.initial_region
    rtt, missed, late, caught, lag = [], [], 0, 0, []
    t0 = time.perf_counter() + 0.01
    for k in range(n):
        start = t0 + k * T
        if realtime:
            _wait_until(start)
        frame = plant.sense(k)
        frames[:, k] = frame
        rows[:, k] = plant.row
        got = None
        if fault == "late" and k == fault_k:
            # Sent one period late: its command cannot make this sample's deadline.
            if realtime:
                _wait_until(start + T)
            sock.sendto(pack_sensor(KIND_STEP, k, frame), addr)
        elif not (fault == "dropped" and k == fault_k):
            sent = time.perf_counter()
            lag.append(sent - start)
            sock.sendto(pack_sensor(KIND_STEP, k, frame), addr)
            deadline = start + T if realtime else sent + _LOCKSTEP_TIMEOUT_S
            got = receive_command(sock, k, deadline)
            if got is not None:
                back = time.perf_counter() - sent
                rtt.append(back)
                late += back > T
                caught += bool(got[1] & STATUS_CAUGHT_UP)
            elif not realtime:
                fail("UDP controller", f"a command for frame {k} within 5 s", "none")
        if got is None:
            missed.append(k)
            cmd = held  # the amplifier keeps the last voltages
        else:
            cmd = got[2]
        commands[:, k] = cmd
        held = cmd
        if k < steps:
            plant.advance(k, cmd[0], cmd[1])
    log = kernel_style_log(plant, frames, commands, rows)
    return HilRun(
        run=InLoopRun(log, commands, frames),
        realtime=realtime,
        round_trip_us=1e6 * np.asarray(rtt),
        missed_deadlines=len(missed),
        missed_samples=missed,
        caught_up_frames=caught,
        fault=fault,
        fault_sample=fault_k,
        late_frames=int(late) if not realtime else 0,
        send_lag_us=1e6 * np.asarray(lag) if realtime else np.zeros(0),
    )
