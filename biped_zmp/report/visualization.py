"""3-D animation of a simulated run: the prototype drawn from a cascade log, as a static HTML file.

The prototype's geometry is a URDF (:func:`prototype_urdf`; the shipped package data
``biped_zmp/report/models/prototype.urdf`` is the default :class:`PrototypeParams`' one) placed
by a never-simulated :class:`~pydrake.multibody.plant.MultibodyPlant` whose joint positions come
from the log (:func:`joint_positions`), recorded by a Meshcat visualizer into one
self-contained page (:func:`animate_log`).  Frames, joints and the SMART drawing are described
in ``docs/visualization.md``.

Examples
--------
>>> from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram   # doctest: +SKIP
>>> from biped_zmp.model.disturbances import FootLoad                          # doctest: +SKIP
>>> log = build_cascade_diagram(CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 1.0)])
...                             ).simulate(3.0)                          # doctest: +SKIP
>>> animate_log(log, None, "out/load_step.html")                         # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.systems.rendering import MultibodyPositionToGeometryPose
from pydrake.trajectories import PiecewisePolynomial

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.smart import SmartLinkage

__all__ = [
    "PROTOTYPE_URDF_PATH",
    "PIVOT_HEIGHT_M",
    "LINKAGE_PLANE_Y_M",
    "LOAD_HOVER_M",
    "LOAD_PARKED_M",
    "ZMP_DISPLAY_LIMIT",
    "SmartDrawing",
    "smart_drawings",
    "prototype_urdf",
    "write_prototype_urdf",
    "VisualizationDiagram",
    "add_prototype",
    "make_meshcat",
    "joint_positions",
    "build_visualization_diagram",
    "animate_log",
]

#: The shipped URDF: :func:`prototype_urdf` of the default :class:`PrototypeParams`.
PROTOTYPE_URDF_PATH = Path(__file__).resolve().parent / "models" / "prototype.urdf"

#: Height of the platform pivot above the ground [m] (a pedestal carries it).
PIVOT_HEIGHT_M = 0.15
#: Lateral (y) position of the SMART linkages' plane [m]: in front of the leg, toward the camera.
LINKAGE_PLANE_Y_M = -0.05
#: Height above the foot at which a load block hovers before it is placed [m].
LOAD_HOVER_M = 0.22
#: Where a load slot that is never used is parked (below the ground, out of view) [m].
LOAD_PARKED_M = -5.0
#: Display range of the ZMP markers, in half foot lengths (the normalised ZMP is clipped to it).
ZMP_DISPLAY_LIMIT = 1.25

_MATERIALS = {
    "ground": (0.86, 0.86, 0.84, 1.0),
    "pedestal": (0.35, 0.35, 0.38, 1.0),
    "platform": (0.42, 0.53, 0.64, 1.0),
    "load_cell": (0.95, 0.60, 0.10, 1.0),
    "foot": (0.28, 0.33, 0.43, 0.85),
    "leg": (0.72, 0.72, 0.76, 1.0),
    "trunk": (0.52, 0.64, 0.82, 0.85),
    "motor": (0.12, 0.12, 0.12, 1.0),
    "com": (0.05, 0.05, 0.05, 1.0),
    "crank": (0.85, 0.15, 0.15, 1.0),
    "coupler": (0.95, 0.78, 0.15, 1.0),
    "rocker": (0.15, 0.65, 0.25, 1.0),
    "pin": (0.9, 0.9, 0.9, 1.0),
    "support": (0.85, 0.08, 0.08, 1.0),
    "zmp": (0.85, 0.10, 0.80, 1.0),
    "cop": (0.10, 0.70, 0.95, 1.0),
    "load": (0.78, 0.62, 0.20, 1.0),
}


# ---------------------------------------------------------------------- SMART drawing
class SmartDrawing:
    """Where a SMART linkage's crank, coupler and rocker are, in the frame of the leg.

    The four-bar's own frame (:mod:`biped_zmp.model.smart`): crank axis ``O2`` at the origin, rocker
    axis ``O4 = (d, 0)``, crank tip ``A = a (cos phi, sin phi)``, rocker tip ``B`` on the circle of
    radius ``c`` about ``O4`` with ``|B - A| = b``, on the assembly branch the parameters name.
    It is placed on the leg (2-D coordinates (x forward, z along the leg)) with ``O4`` at
    ``joint_m`` and ``O2`` at ``joint_m + d * ground_direction``, mirrored if needed so that the
    rocker turns in the leg frame by ``sense * r`` when the joint angle ``r(gamma)`` grows
    (``sense = -1`` for the ankle, whose rocker is on the foot: the foot turns by ``-q_1`` relative
    to the leg; ``+1`` for the trunk).

    Parameters
    ----------
    linkage : SmartLinkage
    joint_m : (float, float)
        ``O4`` in the leg frame [m].
    ground_direction : (float, float)
        Unit vector from ``O4`` to ``O2`` in the leg frame.
    sense : int
        +1 or -1 as above.
    """

    def __init__(self, linkage: SmartLinkage, joint_m, ground_direction, sense: int):
        self.linkage = linkage
        a, b, c, d = linkage.params.lengths
        self.a, self.b, self.c, self.d = a, b, c, d
        self.joint = np.asarray(joint_m, dtype=float)
        g = np.asarray(ground_direction, dtype=float)
        g = g / np.linalg.norm(g)
        # R(theta0) maps the linkage's O4 -> O2 direction (-1, 0) onto g.
        self._theta0 = math.atan2(g[1], g[0]) - math.pi
        self._mirror = 1.0
        gc = linkage.params.motor_angle_centre_rad
        lo, hi = linkage.toggle_motor_angles
        step = 0.01 * (hi - lo)
        turn = self._rocker_angle(gc + step) - self._rocker_angle(gc - step)
        dq = linkage.joint_angle(gc + step) - linkage.joint_angle(gc - step)
        if np.sign(_wrap(turn)) != np.sign(sense * dq):
            self._mirror = -1.0

    # linkage frame -> leg frame
    def _to_leg(self, p):
        vx, vy = p[0] - self.d, self._mirror * (p[1])
        ct, st = math.cos(self._theta0), math.sin(self._theta0)
        return self.joint + np.array([ct * vx - st * vy, st * vx + ct * vy])

    def linkage_points(self, gamma: float):
        """``(O2, A, B, O4)`` in the linkage's own frame [m] for motor angle ``gamma``."""
        a, b, c, d = self.a, self.b, self.c, self.d
        phi = float(self.linkage.crank_angle(float(gamma)))
        A = np.array([a * math.cos(phi), a * math.sin(phi)])
        w = A - np.array([d, 0.0])
        e = math.hypot(*w)
        cb = max(-1.0, min(1.0, (c * c + e * e - b * b) / (2.0 * c * e)))
        sb = math.sqrt(1.0 - cb * cb)
        sig = float(self.linkage.params.assembly_branch)
        u = np.array([cb * w[0] - sig * sb * w[1], cb * w[1] + sig * sb * w[0]]) / e
        B = np.array([d, 0.0]) + c * u
        return np.zeros(2), A, B, np.array([d, 0.0])

    def points(self, gamma: float):
        """``(O2, A, B, O4)`` in the leg frame [m] (x forward, z along the leg)."""
        return tuple(self._to_leg(p) for p in self.linkage_points(gamma))

    def _rocker_angle(self, gamma):
        _, _, B, O4 = self.points(gamma)
        return math.atan2(B[1] - O4[1], B[0] - O4[0])

    def joint_angles(self, gamma: float):
        """Joint angles of the drawn crank, coupler and rocker bodies [rad].

        Crank: direction of ``A - O2`` in the leg frame; coupler: direction of ``B - A`` relative
        to the crank; rocker: direction of ``B - O4`` in the leg frame (each ``atan2(dz, dx)``,
        the convention of the -y joint axes).
        """
        O2, A, B, O4 = self.points(gamma)
        crank = math.atan2(A[1] - O2[1], A[0] - O2[0])
        coupler = math.atan2(B[1] - A[1], B[0] - A[0]) - crank
        rocker = math.atan2(B[1] - O4[1], B[0] - O4[0])
        return crank, _wrap(coupler), rocker


def _wrap(angle):
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def smart_drawings(params: PrototypeParams):
    """The two :class:`SmartDrawing` of the prototype: ``(ankle, trunk)``."""
    ankle = SmartDrawing(SmartLinkage(params.ankle_smart), (0.0, 0.0), (0.0, 1.0), sense=-1)
    trunk = SmartDrawing(
        SmartLinkage(params.trunk_smart), (0.0, params.leg.length_m), (0.0, -1.0), sense=+1
    )
    return ankle, trunk


# ---------------------------------------------------------------------- URDF
def _f(x):
    return f"{float(x):.10g}"


def _xyz(*v):
    return " ".join(_f(x) for x in v)


class _Urdf:
    def __init__(self, name):
        self.lines = [f'<robot name="{name}">']
        for mat, rgba in _MATERIALS.items():
            self.lines.append(f'  <material name="{mat}"><color rgba="{_xyz(*rgba)}"/></material>')

    def link(self, name, visuals, mass=0.01):
        self.lines.append(f'  <link name="{name}">')
        self.lines.append(
            f'    <inertial><mass value="{_f(mass)}"/>'
            '<inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/>'
            "</inertial>"
        )
        for i, (geometry, xyz, rpy, material) in enumerate(visuals):
            self.lines.append(f'    <visual name="{name}_{i}">')
            self.lines.append(f'      <origin xyz="{_xyz(*xyz)}" rpy="{_xyz(*rpy)}"/>')
            self.lines.append(f"      <geometry>{geometry}</geometry>")
            self.lines.append(f'      <material name="{material}"/>')
            self.lines.append("    </visual>")
        self.lines.append("  </link>")

    def joint(self, name, kind, parent, child, xyz=(0, 0, 0), axis=None, limits=None):
        self.lines.append(f'  <joint name="{name}" type="{kind}">')
        self.lines.append(f'    <parent link="{parent}"/><child link="{child}"/>')
        self.lines.append(f'    <origin xyz="{_xyz(*xyz)}" rpy="0 0 0"/>')
        if axis is not None:
            self.lines.append(f'    <axis xyz="{_xyz(*axis)}"/>')
        if limits is not None:
            self.lines.append(
                f'    <limit lower="{_f(limits[0])}" upper="{_f(limits[1])}" '
                'effort="0" velocity="100"/>'
            )
        self.lines.append("  </joint>")

    def text(self):
        return "\n".join(self.lines + ["</robot>", ""])


def _box(x, y, z):
    return f'<box size="{_xyz(x, y, z)}"/>'


def _cyl(r, length):
    return f'<cylinder radius="{_f(r)}" length="{_f(length)}"/>'


def _sphere(r):
    return f'<sphere radius="{_f(r)}"/>'


_ALONG_X = (0.0, math.pi / 2, 0.0)  # a URDF cylinder (along z) turned to lie along x
_ALONG_Y = (math.pi / 2, 0.0, 0.0)  # ... along y
_NONE = (0.0, 0.0, 0.0)
_BACKWARD = (0.0, -1.0, 0.0)  # joint axis: positive angle = backward lean (heel side)


def _bar(name, length, radius, material):
    """Visuals of a linkage bar along local +x from the origin, with pins at both ends."""
    return [
        (_cyl(radius, length), (length / 2, 0, 0), _ALONG_X, material),
        (_cyl(radius * 1.4, 0.008), (0, 0, 0), _ALONG_Y, "pin"),
        (_cyl(radius * 1.4, 0.008), (length, 0, 0), _ALONG_Y, "pin"),
    ]


def prototype_urdf(params: PrototypeParams | None = None) -> str:
    """URDF text of the prototype for visualization (see the module docstring for frames).

    Lengths come from ``params``: foot edges and load-cell positions, ankle height, pivot depth,
    leg and trunk lengths and centres of mass, the four-bar lengths.  Masses and inertias in the
    file are placeholders (the plant that loads it is never simulated).
    """
    p = PrototypeParams() if params is None else params
    f = p.foot
    depth = p.platform.pivot_depth_m
    sole = depth  # sole height above the pivot (platform frame)
    ankle_z = sole + f.ankle_height_m
    length = f.length_m
    centre = f.centre_position_m
    u = _Urdf("biped_zmp_prototype")
    ys = LINKAGE_PLANE_Y_M

    # Ground and pedestal (world-fixed); the pivot axle at the top.
    u.link(
        "pedestal",
        [
            (_box(0.8, 0.5, 0.004), (0, 0, -PIVOT_HEIGHT_M - 0.002), _NONE, "ground"),
            (
                _box(0.06, 0.10, PIVOT_HEIGHT_M - 0.012),
                (0, 0, -(PIVOT_HEIGHT_M + 0.012) / 2),
                _NONE,
                "pedestal",
            ),
            (_cyl(0.012, 0.16), (0, 0, 0), _ALONG_Y, "pedestal"),
        ],
    )
    u.joint("pedestal_weld", "fixed", "world", "pedestal", (0, 0, PIVOT_HEIGHT_M))
    # Platform: plate under the foot, load cells at their positions, sole at `depth`.
    cell_h = min(0.02, 0.4 * depth)
    plate_top = sole - cell_h
    plate_t = min(0.015, 0.5 * plate_top) if plate_top > 0 else 0.01
    platform = [
        (
            _box(length + 0.22, 0.24, plate_t),
            (centre, 0, plate_top - plate_t / 2),
            _NONE,
            "platform",
        ),
        (
            _box(0.03, 0.08, max(plate_top - plate_t, 1e-3)),
            (0, 0, (plate_top - plate_t) / 2),
            _NONE,
            "platform",
        ),
    ]
    u.link("platform", platform)
    u.joint("platform_tilt", "revolute", "pedestal", "platform", (0, 0, 0), _BACKWARD, (-0.6, 0.6))
    # Foot (rigid on the platform through the cells): sole plate, ankle bracket, the support
    # segment between the edges on the sole (red bar, wider than the foot so it shows), cells.
    foot_t = 0.012
    foot = [
        (_box(length, 0.11, foot_t), (centre, 0, sole + foot_t / 2), _NONE, "foot"),
        (
            _box(0.03, 0.07, ankle_z - sole - foot_t),
            (0, 0, (ankle_z + sole + foot_t) / 2),
            _NONE,
            "foot",
        ),
        (_cyl(0.011, 0.09), (0, 0, ankle_z), _ALONG_Y, "foot"),
        (_box(length, 0.15, 0.003), (centre, 0, sole), _NONE, "support"),
        (_box(0.004, 0.15, 0.02), (f.rear_edge_position_m, 0, sole + 0.004), _NONE, "support"),
        (_box(0.004, 0.15, 0.02), (f.front_edge_position_m, 0, sole + 0.004), _NONE, "support"),
    ]
    for s in (f.rear_cell_position_m, f.front_cell_position_m):
        foot.append((_cyl(0.014, cell_h), (s, 0, sole - cell_h / 2), _NONE, "load_cell"))
    u.link("foot", foot)
    u.joint("foot_on_cells", "fixed", "platform", "foot")
    # Leg: shank from the ankle to the hip, centre-of-mass marker, the two motor cans.
    l1, l2 = p.leg.length_m, p.trunk.length_m
    ankle_draw, trunk_draw = smart_drawings(p)
    leg = [
        (_cyl(0.016, l1), (0, 0, l1 / 2), _NONE, "leg"),
        (_sphere(0.013), (0, ys - 0.012, p.leg.com_distance_m), _NONE, "com"),
    ]
    for drawing in (ankle_draw, trunk_draw):
        o2 = drawing.points(drawing.linkage.params.motor_angle_centre_rad)[0]
        leg.append((_cyl(0.017, 0.05), (o2[0], ys + 0.03, o2[1]), _ALONG_Y, "motor"))
    u.link("leg", leg)
    u.joint("ankle", "revolute", "foot", "leg", (0, 0, ankle_z), _BACKWARD, (-1.0, 1.0))
    # Trunk: body above the hip, centre-of-mass marker (in front of the body).
    u.link(
        "trunk",
        [
            (_box(0.07, 0.07, l2), (0, 0, l2 / 2), _NONE, "trunk"),
            (_cyl(0.012, 0.10), (0, 0, 0), _ALONG_Y, "trunk"),
            (_sphere(0.013), (0, ys - 0.012, p.trunk.com_distance_m), _NONE, "com"),
        ],
    )
    u.joint("hip", "revolute", "leg", "trunk", (0, 0, l1), _BACKWARD, (-1.5, 1.5))
    # SMART linkages: crank on the leg at O2, coupler on the crank tip, rocker at the joint O4.
    for name, drawing in (("ankle", ankle_draw), ("trunk", trunk_draw)):
        O2, _, _, O4 = drawing.points(drawing.linkage.params.motor_angle_centre_rad)
        u.link(f"{name}_crank", _bar(name, drawing.a, 0.005, "crank"))
        u.joint(
            f"{name}_crank_angle",
            "continuous",
            "leg",
            f"{name}_crank",
            (O2[0], ys, O2[1]),
            _BACKWARD,
        )
        u.link(f"{name}_coupler", _bar(name, drawing.b, 0.0035, "coupler"))
        u.joint(
            f"{name}_coupler_angle",
            "continuous",
            f"{name}_crank",
            f"{name}_coupler",
            (drawing.a, -0.006, 0),
            _BACKWARD,
        )
        u.link(f"{name}_rocker", _bar(name, drawing.c, 0.0045, "rocker"))
        u.joint(
            f"{name}_rocker_angle",
            "continuous",
            "leg",
            f"{name}_rocker",
            (O4[0], ys - 0.004, O4[1]),
            _BACKWARD,
        )
    # ZMP markers on the sole, at the camera side of the support segment.
    half = 0.5 * length
    limit = (centre - 2 * half, centre + 2 * half)
    u.link("zmp_marker", [(_sphere(0.013), (0, 0, 0), _NONE, "zmp")])
    u.joint("zmp_measured", "prismatic", "foot", "zmp_marker", (0, -0.078, sole), (1, 0, 0), limit)
    u.link("cop_marker", [(_sphere(0.009), (0, 0, 0), _NONE, "cop")])
    u.joint(
        "zmp_true", "prismatic", "foot", "cop_marker", (0, -0.078, sole + 0.022), (1, 0, 0), limit
    )
    # Load blocks: slide along the foot, hover above it until placed.
    top = sole + foot_t
    for k in (1, 2):
        u.link(f"load_{k}_carriage", [])
        u.joint(
            f"load_{k}_position",
            "prismatic",
            "foot",
            f"load_{k}_carriage",
            (0, 0, top),
            (1, 0, 0),
            (-1.0, 1.0),
        )
        u.link(f"load_{k}", [(_box(0.035, 0.05, 0.035), (0, 0, 0.0175), _NONE, "load")])
        u.joint(
            f"load_{k}_lift",
            "prismatic",
            f"load_{k}_carriage",
            f"load_{k}",
            (0, 0, 0),
            (0, 0, 1),
            (LOAD_PARKED_M - 1, 1.0),
        )
    return u.text()


def write_prototype_urdf(
    path: str | Path = PROTOTYPE_URDF_PATH, params: PrototypeParams | None = None
) -> Path:
    """Write :func:`prototype_urdf` to ``path`` (default: the shipped package data)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = (
        '<?xml version="1.0"?>\n<!-- Generated by biped_zmp.report.visualization.'
        "write_prototype_urdf() from PrototypeParams(); do not edit by hand. -->\n"
    )
    path.write_text(header + prototype_urdf(params))
    return path


def _urdf_for(params: PrototypeParams):
    """(text, path): the shipped file when it matches ``params``' geometry, else generated."""
    text = prototype_urdf(params)
    if PROTOTYPE_URDF_PATH.exists():
        shipped = PROTOTYPE_URDF_PATH.read_text()
        if shipped.endswith(text):
            return None, PROTOTYPE_URDF_PATH
    return text, None


# ---------------------------------------------------------------------- diagram
@dataclass
class VisualizationDiagram:
    """The visualization-only diagram and handles to its parts."""

    diagram: object
    plant: object
    scene_graph: object
    visualizer: object
    meshcat: object
    source: object


def add_prototype(plant, params: PrototypeParams | None = None):
    """Add the prototype model to ``plant`` (shipped URDF or generated); return the instance."""
    p = PrototypeParams() if params is None else params
    text, path = _urdf_for(p)
    parser = Parser(plant)
    if path is not None:
        return parser.AddModels(str(path))[0]
    return parser.AddModelsFromString(text, "urdf")[0]


_MESHCAT = {}  # pid -> the process's one Meshcat server


def make_meshcat():
    """The process's Meshcat server (loopback only, ephemeral port), cleared for reuse.

    One server per process, never released: Drake's Meshcat aborts the process when it is
    destroyed off the main thread (``meshcat.cc ~Impl IsThread(main_thread_id_)``), which a
    garbage collection on a worker thread (e.g. a process pool's manager) can trigger.
    """
    from pydrake.geometry import Meshcat, MeshcatParams  # Meshcat: loaded only to animate

    meshcat = _MESHCAT.get(os.getpid())
    if meshcat is None:
        meshcat = _MESHCAT[os.getpid()] = Meshcat(MeshcatParams(host="localhost", port=0))
    else:
        meshcat.Delete()
        meshcat.DeleteRecording()
    return meshcat


def joint_positions(log, params: PrototypeParams | None, plant):
    """Times and joint positions of the visualization plant from a cascade log.

    Parameters
    ----------
    log : CascadeLog (or anything with ``.t`` and ``[name]``)
        Needs ``state`` (8 x N, :data:`biped_zmp.model.plant.PlantState`); uses ``platform_motion``,
        ``zmp``, ``true_zmp`` and ``foot_loads`` when logged.
    params : PrototypeParams or None
    plant : MultibodyPlant
        Finalized, holding :func:`add_prototype`'s model.

    Returns
    -------
    t : (N,) array [s]
    Q : (plant.num_positions(), N) array
    """
    p = PrototypeParams() if params is None else params
    t = np.asarray(log.t, dtype=float)
    n = t.size
    signals = getattr(log, "signals", None)

    def has(name):
        return name in signals if signals is not None else True

    x = np.asarray(log["state"])
    gamma1, gamma2, q1, q2 = x[0], x[1], x[2], x[3]
    tilt = np.asarray(log["platform_motion"])[0] if has("platform_motion") else np.zeros(n)
    centre, half = p.foot.centre_position_m, 0.5 * p.foot.length_m

    def along(name):
        if not has(name):
            return np.full(n, centre)
        z = np.clip(np.asarray(log[name])[0], -ZMP_DISPLAY_LIMIT, ZMP_DISPLAY_LIMIT)
        return centre + half * np.nan_to_num(z)

    Q = np.zeros((plant.num_positions(), n))

    def put(joint, values):
        Q[plant.GetJointByName(joint).position_start()] = values

    put("platform_tilt", tilt)
    put("ankle", q1)
    put("hip", q2)
    for name, drawing, gamma in zip(("ankle", "trunk"), smart_drawings(p), (gamma1, gamma2)):
        lo, hi = drawing.linkage.toggle_motor_angles
        angles = np.array([drawing.joint_angles(float(np.clip(g, lo, hi))) for g in gamma]).T
        # Unwrap so the first-order hold never interpolates across +-pi.
        for row, part in enumerate(("crank", "coupler", "rocker")):
            put(f"{name}_{part}_angle", np.unwrap(angles[row]))
    put("zmp_measured", along("zmp"))
    put("zmp_true", along("true_zmp"))
    loads = np.asarray(log["foot_loads"]) if has("foot_loads") else np.zeros((4, n))
    for k in (1, 2):
        mass, pos = loads[2 * k - 2], loads[2 * k - 1]
        on = mass > 0
        if not on.any():
            put(f"load_{k}_position", np.full(n, centre))
            put(f"load_{k}_lift", np.full(n, LOAD_PARKED_M))
            continue
        # Absent: hover above where the slot's nearest placement (in time) puts it.
        idx = np.nonzero(on)[0]
        nearest = idx[np.clip(np.searchsorted(idx, np.arange(n)), 0, idx.size - 1)]
        put(f"load_{k}_position", np.where(on, pos, pos[nearest]))
        put(f"load_{k}_lift", np.where(on, 0.0, LOAD_HOVER_M))
    return t, Q


def build_visualization_diagram(
    params: PrototypeParams | None, t, Q, meshcat=None, *, frames_per_second: float = 30.0
) -> VisualizationDiagram:
    """TrajectorySource(Q(t), first-order hold) -> MultibodyPositionToGeometryPose ->
    SceneGraph -> MeshcatVisualizer (publishing at ``frames_per_second``)."""
    # pydrake.geometry (SceneGraph, Meshcat) is loaded only to animate.
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, SceneGraph

    meshcat = make_meshcat() if meshcat is None else meshcat
    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    plant = MultibodyPlant(time_step=0.0)
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    add_prototype(plant, params)
    plant.Finalize()
    if Q.shape[0] != plant.num_positions():
        raise ValueError(
            f"Q has {Q.shape[0]} rows; the visualization plant has "
            f"{plant.num_positions()} positions"
        )
    traj = PiecewisePolynomial.FirstOrderHold(t, Q) if len(t) > 1 else PiecewisePolynomial(Q[:, :1])
    source = builder.AddSystem(TrajectorySource(traj))
    source.set_name("logged_positions")
    to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(plant, input_multibody_state=False))
    builder.Connect(source.get_output_port(), to_pose.get_input_port())
    builder.Connect(
        to_pose.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id())
    )
    vis = MeshcatVisualizer.AddToBuilder(
        builder,
        scene_graph,
        meshcat,
        MeshcatVisualizerParams(publish_period=1.0 / frames_per_second),
    )
    diagram = builder.Build()
    diagram.set_name("biped_zmp_visualization")
    return VisualizationDiagram(
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        visualizer=vis,
        meshcat=meshcat,
        source=source,
    )


def animate_log(
    log,
    params: PrototypeParams | None,
    html_path,
    *,
    realtime_rate: float = 1.0,
    frames_per_second: float = 30.0,
    max_duration_s: float | None = None,
    meshcat=None,
) -> Path:
    """Record the prototype moving as in ``log`` and write a self-contained HTML animation.

    Parameters
    ----------
    log : CascadeLog
        A run of :func:`biped_zmp.simulation.cascade.build_cascade_diagram` (see
        :func:`joint_positions` for the signals used).
    params : PrototypeParams or None
        The prototype the log was run with (None: defaults).
    html_path : path
        Where to write ``Meshcat.StaticHtml()`` (directories are created).
    realtime_rate : float
        Playback speed relative to simulated time (0.5 plays at half speed).
    frames_per_second : float
        Recording rate (the log is resampled to it; keeps the file small).
    max_duration_s : float, optional
        Only the first ``max_duration_s`` seconds of the log are animated.
    meshcat : pydrake.geometry.Meshcat, optional
        Reuse a server (default: a new loopback one, :func:`make_meshcat`).

    Returns
    -------
    Path of the HTML file.  It opens in any browser without a server or network: the page
    holds meshcat's JavaScript, the scene and the animation (play it from the "Animations"
    panel; it autoplays once and loops).
    """
    from pydrake.geometry import MeshcatAnimation  # Meshcat: loaded only to animate

    if not (realtime_rate > 0 and math.isfinite(realtime_rate)):
        raise ValueError(f"realtime_rate = {realtime_rate!r} is outside the allowed range: > 0")
    if not (frames_per_second > 0 and math.isfinite(frames_per_second)):
        raise ValueError(
            f"frames_per_second = {frames_per_second!r} is outside the allowed range: > 0"
        )
    html_path = Path(html_path)
    p = PrototypeParams() if params is None else params
    meshcat = make_meshcat() if meshcat is None else meshcat
    # A throwaway plant just to learn the position layout.
    layout = MultibodyPlant(time_step=0.0)
    add_prototype(layout, p)
    layout.Finalize()
    t, Q = joint_positions(log, p, layout)
    if max_duration_s is not None:
        keep = t <= t[0] + max_duration_s
        t, Q = t[keep], Q[:, keep]
    t_play = (t - t[0]) / realtime_rate
    vis = build_visualization_diagram(p, t_play, Q, meshcat, frames_per_second=frames_per_second)
    meshcat.Delete()
    # Side view from -y (toes to the right), slightly from the front and above.
    meshcat.SetCameraPose(np.array([0.30, -1.05, 0.55]), np.array([0.0, 0.0, 0.40]))
    meshcat.SetProperty("/Axes", "visible", False)
    simulator = Simulator(vis.diagram)
    animation = vis.visualizer.StartRecording(set_transforms_while_recording=False)
    simulator.Initialize()
    simulator.AdvanceTo(float(t_play[-1]))
    vis.visualizer.StopRecording()
    animation.set_loop_mode(MeshcatAnimation.LoopMode.kLoopRepeat)
    animation.set_autoplay(True)
    vis.visualizer.PublishRecording()
    html_path.parent.mkdir(parents=True, exist_ok=True)
    html_path.write_text(meshcat.StaticHtml())
    return html_path


def _main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description="Write the prototype URDF package data (from the default parameters).",
        epilog="example: python -m biped_zmp.report.visualization --write-urdf",
    )
    parser.add_argument(
        "--write-urdf", action="store_true", help=f"(re)write {PROTOTYPE_URDF_PATH}"
    )
    args = parser.parse_args(argv)
    if args.write_urdf:
        print("wrote", write_prototype_urdf())
    else:
        parser.print_help()
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
