"""Object URDFs and grasp geometry of the objects, in pure Python (no pybullet).

:func:`object_urdf` fills the templates ``urdf/objects/<shape>.urdf.in`` from an
:class:`~kgad.design.ObjectSpec`: mass from the spec, inertia from the geometry. A new object of a
known shape needs no code change, only a spec.

Shapes:
    box        a solid box of the spec's extents.
    cylinder   vertical axis, radius = mean of the x and y extents / 2, height = z extent.
    ellipsoid  the shipped unit sphere ``urdf/objects/unit_sphere.obj`` scaled to the semi-axes;
               PyBullet collides with the convex hull of the scaled vertices.
    gear       one link with ``1 + teeth`` collision shapes: a root cylinder of radius
               ``tip - tooth_height`` and ``teeth`` tooth boxes of radial height ``tooth_height``
               reaching the tip circle (the x/y extent), evenly spaced with tooth 0 along the
               object's +x axis. The teeth are ``TOOTH_Z_INSET`` shorter at each face than the rim,
               so the gear stands on its root cylinder (few table contacts); the pads touch the
               teeth, so the grasp depends on the gear's yaw.

:func:`jaw_alignment` gives, per shape, the wrist yaws (relative to the object) at which the jaws
are aligned with it: the relative yaw ``object_yaw - wrist_yaw`` must equal ``phase`` modulo
``period`` (period 0: any yaw is aligned).
"""

from __future__ import annotations

import math
from pathlib import Path
from string import Template

import kgad
from kgad.facts import ObjectSpec

#: Supported object shapes.
SHAPES: tuple[str, ...] = ("box", "cylinder", "ellipsoid", "gear")
#: Display colour per shape (RGBA).
COLORS: dict[str, tuple[float, float, float, float]] = {
    "box": (0.6, 0.62, 0.66, 1.0),
    "ellipsoid": (0.95, 0.9, 0.75, 1.0),
    "cylinder": (0.5, 0.5, 0.45, 1.0),
    "gear": (0.45, 0.47, 0.5, 1.0),
}
#: How much shorter the gear's teeth are than the rim at each face [m].
TOOTH_Z_INSET = 0.0005
#: Radial overlap of a tooth box into the root cylinder [m] (a solid compound, no seam).
TOOTH_OVERLAP = 0.0005
#: Tangential width of a tooth box as a fraction of the root pitch (the root circle's arc per tooth).
TOOTH_WIDTH_FRACTION = 0.5


def urdf_dir() -> Path:
    """The repository's ``urdf/`` folder."""
    path = Path(kgad.__file__).resolve().parent.parent / "urdf"
    if not path.is_dir():
        raise FileNotFoundError(f"kgad's urdf folder is missing: expected it at {path}")
    return path


def _template(name: str) -> Template:
    path = urdf_dir() / "objects" / name
    if not path.is_file():
        raise FileNotFoundError(f"object URDF template is missing: expected it at {path}")
    return Template(path.read_text())


def _f(v: float) -> str:
    return f"{v:.9g}"


def box_inertia(mass: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Principal inertia of a solid box of full extents x, y, z [kg m^2]."""
    return (mass * (y * y + z * z) / 12.0, mass * (x * x + z * z) / 12.0, mass * (x * x + y * y) / 12.0)


def cylinder_inertia(mass: float, radius: float, height: float) -> tuple[float, float, float]:
    """Principal inertia of a solid cylinder with a vertical axis [kg m^2]."""
    side = mass * (3.0 * radius * radius + height * height) / 12.0
    return (side, side, 0.5 * mass * radius * radius)


def ellipsoid_inertia(mass: float, a: float, b: float, c: float) -> tuple[float, float, float]:
    """Principal inertia of a solid ellipsoid of semi-axes a, b, c [kg m^2]."""
    return (mass * (b * b + c * c) / 5.0, mass * (a * a + c * c) / 5.0, mass * (a * a + b * b) / 5.0)


def gear_radii(spec: ObjectSpec) -> tuple[float, float]:
    """(tip radius, root radius) of a gear spec [m]."""
    tip = 0.25 * (spec.size[0] + spec.size[1])
    if spec.teeth < 1 or not 0.0 < spec.tooth_height < tip:
        raise ValueError(
            f"gear {spec.id!r} needs teeth >= 1 and 0 < tooth_height < tip radius {tip:.6g} m; "
            f"got teeth={spec.teeth!r}, tooth_height={spec.tooth_height!r}"
        )
    return tip, tip - spec.tooth_height


def gear_teeth(spec: ObjectSpec) -> list[tuple[float, float, float, float, float]]:
    """Tooth boxes of a gear: (centre x, centre y, yaw, radial extent, tangential width) [m, rad]."""
    tip, root = gear_radii(spec)
    radial = spec.tooth_height + TOOTH_OVERLAP
    centre = tip - 0.5 * radial
    width = TOOTH_WIDTH_FRACTION * 2.0 * math.pi * root / spec.teeth
    out = []
    for k in range(spec.teeth):
        th = 2.0 * math.pi * k / spec.teeth
        out.append((centre * math.cos(th), centre * math.sin(th), th, radial, width))
    return out


def object_urdf(spec: ObjectSpec) -> str:
    """The URDF text of ``spec`` (one link named ``object``, its origin at the centre)."""
    sx, sy, sz = (float(v) for v in spec.size)
    common = {
        "name": f"kgad_{spec.id or spec.shape}",
        "mass": _f(spec.mass),
        "sx": _f(sx),
        "sy": _f(sy),
        "sz": _f(sz),
        "rgba": " ".join(_f(c) for c in COLORS.get(spec.shape, (0.7, 0.7, 0.7, 1.0))),
    }
    if spec.shape == "box":
        inertia = box_inertia(spec.mass, sx, sy, sz)
        extra: dict[str, str] = {}
    elif spec.shape == "cylinder":
        r = 0.25 * (sx + sy)
        inertia = cylinder_inertia(spec.mass, r, sz)
        extra = {"radius": _f(r)}
    elif spec.shape == "ellipsoid":
        a, b, c = 0.5 * sx, 0.5 * sy, 0.5 * sz
        inertia = ellipsoid_inertia(spec.mass, a, b, c)
        mesh = urdf_dir() / "objects" / "unit_sphere.obj"
        if not mesh.is_file():
            raise FileNotFoundError(f"unit sphere mesh is missing: expected it at {mesh}")
        extra = {"a": _f(a), "b": _f(b), "c": _f(c), "mesh": str(mesh)}
    elif spec.shape == "gear":
        tip, root = gear_radii(spec)
        mean = 0.5 * (tip + root)
        inertia = cylinder_inertia(spec.mass, mean, sz)
        tooth_z = max(sz - 2.0 * TOOTH_Z_INSET, 0.5 * sz)
        rgba = common["rgba"]
        shapes = [
            "    <visual>\n"
            f'      <geometry><cylinder radius="{_f(root)}" length="{_f(sz)}"/></geometry>\n'
            f'      <material name="kgad_gear"><color rgba="{rgba}"/></material>\n'
            "    </visual>\n"
            "    <collision>\n"
            f'      <geometry><cylinder radius="{_f(root)}" length="{_f(sz)}"/></geometry>\n'
            "    </collision>"
        ]
        for x, y, yaw, radial, width in gear_teeth(spec):
            origin = f'<origin xyz="{_f(x)} {_f(y)} 0" rpy="0 0 {_f(yaw)}"/>'
            box = f'<box size="{_f(radial)} {_f(width)} {_f(tooth_z)}"/>'
            shapes.append(
                f"    <visual>\n      {origin}\n      <geometry>{box}</geometry>\n"
                f'      <material name="kgad_gear"><color rgba="{rgba}"/></material>\n    </visual>\n'
                f"    <collision>\n      {origin}\n      <geometry>{box}</geometry>\n    </collision>"
            )
        extra = {
            "shapes": "\n".join(shapes),
            "teeth": str(spec.teeth),
            "tooth_height": _f(spec.tooth_height),
            "tip_radius": _f(tip),
            "root_radius": _f(root),
            "mean_radius": _f(mean),
        }
    else:
        raise ValueError(f"object shape {spec.shape!r} is not supported; supported: {', '.join(SHAPES)}")
    values = {**common, **extra, "ixx": _f(inertia[0]), "iyy": _f(inertia[1]), "izz": _f(inertia[2])}
    return _template(f"{spec.shape}.urdf.in").substitute(values)


def jaw_alignment(spec: ObjectSpec) -> tuple[float, float]:
    """(period, phase) [rad] of the aligned relative yaws ``object_yaw - wrist_yaw``.

    The jaws close along the wrist's y axis. Box: jaws across the object's y extent (period pi/2
    when square in x-y, else pi). Ellipsoid: across its y axis (period pi; any yaw when round in
    x-y). Cylinder: any yaw (period 0). Gear: a tooth tip facing each pad, i.e. a tooth along the
    jaw axis (period 2 pi / teeth, phase pi/2 modulo it).
    """
    sx, sy = spec.size[0], spec.size[1]
    round_xy = math.isclose(sx, sy, rel_tol=1e-6)
    if spec.shape == "box":
        return (0.5 * math.pi if round_xy else math.pi), 0.0
    if spec.shape == "ellipsoid":
        return (0.0 if round_xy else math.pi), 0.0
    if spec.shape == "gear":
        period = 2.0 * math.pi / max(spec.teeth, 1)
        return period, math.fmod(0.5 * math.pi, period)
    return 0.0, 0.0


def yaw_error(relative_yaw: float, period: float, phase: float) -> float:
    """Signed distance [rad] of ``relative_yaw`` from the nearest aligned value, in
    [-period/2, period/2); turning the wrist by this much (``wrist += error``) aligns it."""
    if period <= 0.0:
        return 0.0
    return (relative_yaw - phase + 0.5 * period) % period - 0.5 * period


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
