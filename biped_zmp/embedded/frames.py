"""The UDP frames between a robot's driver (or the simulated plant) and the controller.

Little-endian, one datagram each.  Sensor frame (driver -> controller, 104 bytes): uint32
magic ``BZSF``, uint32 kind (0 step, 1 reset, 2 stop), uint32 sequence number (the sample
index), uint32 flags (0), then 11 float64: t [s], rear and front load cell [N], gamma_1,
gamma_2 [motor rad], their speeds [motor rad/s], the ankle set point (position, speed,
acceleration), the ZMP reference.  A reset frame carries the trunk set point in gamma_2 and
the cells at rest.  Command frame (controller -> driver, 96 bytes): uint32 magic ``BZCM``,
uint32 the sensor frame's sequence number, uint32 status (bit 0: missed samples were caught
up, bit 1: no contact), uint32 active region, then 10 float64: u_1, u_2 [V], phi_1, phi_2,
the trunk set point (position, speed, acceleration), the ZMP estimate, the ZMP error, contact
valid.  ``docs/embedded.md`` has the table.
"""

from __future__ import annotations

import struct

import numpy as np

__all__ = [
    "SENSOR_MAGIC",
    "COMMAND_MAGIC",
    "KIND_STEP",
    "KIND_RESET",
    "KIND_STOP",
    "RESET_SEQ",
    "STATUS_CAUGHT_UP",
    "STATUS_NO_CONTACT",
    "SENSOR_FORMAT",
    "COMMAND_FORMAT",
    "pack_sensor",
    "unpack_command",
]

SENSOR_MAGIC = int.from_bytes(b"BZSF", "little")
COMMAND_MAGIC = int.from_bytes(b"BZCM", "little")
KIND_STEP, KIND_RESET, KIND_STOP = 0, 1, 2
#: The sequence number of a reset frame (its answer is told from a step's by it).
RESET_SEQ = 0xFFFFFFFF
STATUS_CAUGHT_UP = 1
STATUS_NO_CONTACT = 2
#: struct formats (little-endian, no padding).
SENSOR_FORMAT = struct.Struct("<4I11d")
COMMAND_FORMAT = struct.Struct("<4I10d")


def pack_sensor(kind: int, seq: int, frame) -> bytes:
    """A sensor frame: ``frame`` holds the 11 values of
    :data:`~biped_zmp.embedded.plant_side.FRAME_FIELDS`."""
    return SENSOR_FORMAT.pack(SENSOR_MAGIC, kind, seq, 0, *[float(v) for v in frame])


def unpack_command(data: bytes):
    """``(seq, status, command)`` of a command frame; ``command`` in the order of
    :data:`~biped_zmp.embedded.plant_side.COMMAND_FIELDS` (the region last).  None for a
    datagram that is not one."""
    if len(data) != COMMAND_FORMAT.size:
        return None
    magic, seq, status, region, *values = COMMAND_FORMAT.unpack(data)
    if magic != COMMAND_MAGIC:
        return None
    return seq, status, np.array(values + [float(region)])
