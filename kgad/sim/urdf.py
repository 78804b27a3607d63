"""The gripper's and the robot's URDF text, templated from a :class:`~kgad.design.Design`.

Pure Python (no pybullet): :func:`gripper_urdf` fills ``urdf/gripper.urdf.in`` with the
design's dimensions, masses and inertias (:func:`gripper_geometry`), and :func:`robot_urdf` mounts
that gripper on the pybullet_data KUKA iiwa.
"""

from __future__ import annotations

from pathlib import Path
from string import Template

import pybullet_data

from kgad import mechanics
from kgad.design import Design
from kgad.sim.objects import box_inertia, urdf_dir

#: Flange offset of the KUKA link 7 frame (where the gripper palm is mounted) [m].
FLANGE_Z = 0.045
#: Palm thickness [m].
PALM_THICKNESS = 0.02
#: Palm mass [kg]: fixed (a housing with the screw drive; it does not scale with the fingers).
PALM_MASS = 0.25
#: Lightest finger link [kg] (keeps tiny fingers numerically well-conditioned).
MIN_FINGER_MASS = 0.005
#: Height of the TCP above the fingertips [m] (or half the finger length if that is smaller).
TCP_ABOVE_TIP = 0.01
#: The pad ends this far above the fingertip, so the tip itself is the rigid finger [m].
PAD_TIP_GAP = 0.002
#: Density of the elastomer pads [kg/m^3] (rubbers and polyurethanes are 0.9-1.3 t/m^3).
PAD_DENSITY = 1100.0

__all__ = ["gripper_geometry", "gripper_urdf", "robot_urdf"]


def _template() -> Template:
    path = urdf_dir() / "gripper.urdf.in"
    if not path.is_file():
        raise FileNotFoundError(f"gripper URDF template is missing: expected it at {path}")
    return Template(path.read_text())


def gripper_geometry(design: Design, pad_thickness: float) -> dict[str, float]:
    """Derived dimensions of the gripper [m, kg] (in the palm frame, z from flange toward tips)."""
    h, x_w, length, stroke = design.finger_thickness, design.finger_width, design.length, design.stroke
    palm_x = max(x_w, 0.04)
    palm_y = stroke + 2.0 * (h + pad_thickness) + 0.01
    finger_mass = max(mechanics.finger_mass(design.finger_density, length, x_w, h), MIN_FINGER_MASS)
    tcp_above_tip = min(TCP_ABOVE_TIP, 0.5 * length)
    pad_length = max(length - PAD_TIP_GAP, 0.5 * length)
    return {
        "pad_thickness": pad_thickness,
        "pad_length": pad_length,
        "pad_tip_gap": length - pad_length,
        "pad_cy": 0.5 * pad_thickness,
        "pad_cz": 0.5 * pad_length,
        "pad_mass": max(PAD_DENSITY * pad_length * x_w * pad_thickness, 1e-4),
        "palm_x": palm_x,
        "palm_y": palm_y,
        "palm_z": PALM_THICKNESS,
        "palm_cz": 0.5 * PALM_THICKNESS,
        "palm_mass": PALM_MASS,
        "finger_mass": finger_mass,
        "finger_cy": pad_thickness + 0.5 * h,
        "finger_cz": 0.5 * length,
        "half_stroke": 0.5 * stroke,
        "tcp_above_tip": tcp_above_tip,
        "tcp_z": PALM_THICKNESS + length - tcp_above_tip,
        # flange to TCP along the gripper axis
        "flange_to_tcp": FLANGE_Z + PALM_THICKNESS + length - tcp_above_tip,
    }


def gripper_urdf(design: Design, pad_thickness: float) -> str:
    """The gripper URDF text (a standalone ``<robot>``) filled from the template."""
    g = gripper_geometry(design, pad_thickness)
    pi = box_inertia(g["palm_mass"], g["palm_x"], g["palm_y"], g["palm_z"])
    fi = box_inertia(g["finger_mass"], design.finger_width, design.finger_thickness, design.length)
    di = box_inertia(g["pad_mass"], design.finger_width, pad_thickness, g["pad_length"])
    values = {
        **{k: f"{v:.9g}" for k, v in g.items()},
        "length": f"{design.length:.9g}",
        "force": f"{design.force:.9g}",
        "friction": f"{design.friction:.9g}",
        "stroke": f"{design.stroke:.9g}",
        "finger_width": f"{design.finger_width:.9g}",
        "finger_thickness": f"{design.finger_thickness:.9g}",
        "finger_density": f"{design.finger_density:.9g}",
        "finger_force": f"{0.5 * design.force:.9g}",
        "finger_velocity": "1.0",
        "palm_ixx": f"{pi[0]:.9g}",
        "palm_iyy": f"{pi[1]:.9g}",
        "palm_izz": f"{pi[2]:.9g}",
        "finger_ixx": f"{fi[0]:.9g}",
        "finger_iyy": f"{fi[1]:.9g}",
        "finger_izz": f"{fi[2]:.9g}",
        "pad_ixx": f"{di[0]:.9g}",
        "pad_iyy": f"{di[1]:.9g}",
        "pad_izz": f"{di[2]:.9g}",
    }
    return _template().substitute(values)


def robot_urdf(design: Design, pad_thickness: float, visuals: bool = True) -> str:
    """One URDF: the pybullet_data KUKA iiwa (mesh paths made absolute) with the gripper fixed to
    ``lbr_iiwa_link_7`` at the flange. Loaded as one rigid multibody (no constraint drift)."""
    kuka_dir = Path(pybullet_data.getDataPath()) / "kuka_iiwa"
    kuka = (kuka_dir / "model.urdf").read_text()
    kuka = kuka.replace('filename="meshes/', f'filename="{kuka_dir / "meshes"}/')
    gripper = gripper_urdf(design, pad_thickness)
    body = gripper[gripper.index(">", gripper.index("<robot")) + 1 : gripper.rindex("</robot>")]
    mount = (
        '  <joint name="gripper_mount" type="fixed">\n'
        '    <parent link="lbr_iiwa_link_7"/>\n    <child link="gripper_palm"/>\n'
        f'    <origin xyz="0 0 {FLANGE_Z}" rpy="0 0 0"/>\n  </joint>\n'
    )
    text = kuka[: kuka.rindex("</robot>")] + mount + body + "</robot>\n"
    if not visuals:
        import re

        text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    return text
