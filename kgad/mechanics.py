"""Closed-form mechanics of the two-finger translational gripper (paper section 2.2).

Pure functions of SI quantities; the knowledge graph names them in its rule nodes and the
reasoning code evaluates them. No torch, no pybullet.
"""

from __future__ import annotations

import math

#: Standard gravity [m/s^2] (the simulation uses the same value).
G = 9.81


def required_capacity(mass: float, accel: float, safety: float, g: float = G) -> float:
    """Tangential load the grip must hold when lifting with acceleration a: m (g + a) s  [N]."""
    return mass * (g + accel) * safety


def min_clamping_force(mass: float, accel: float, safety: float, friction: float, g: float = G) -> float:
    """Least total clamping force F so friction holds the load: F >= m (g + a) s / mu  [N].

    F is the sum of both jaws' normal forces (F = 2 F_n), so the friction capacity is mu * F.
    """
    if friction <= 0:
        raise ValueError(f"friction={friction!r} must be positive")
    return required_capacity(mass, accel, safety, g) / friction


def min_friction(mass: float, accel: float, safety: float, force: float, g: float = G) -> float:
    """Least friction coefficient for a total clamping force F: mu >= m (g + a) s / F."""
    if force <= 0:
        raise ValueError(f"force={force!r} must be positive")
    return mass * (g + accel) * safety / force


def friction_capacity(friction: float, force: float) -> float:
    """Largest tangential load the two jaws hold without slipping: mu * F  [N]."""
    return friction * force


def min_stroke(object_width: float, clearance: float) -> float:
    """Geometric feasibility, opening: the stroke must let the object in with a clearance on each side."""
    return object_width + 2.0 * clearance


def min_finger_length(object_height: float, safety_distance: float, grasp_fraction: float = 0.5) -> float:
    """Geometric feasibility, reach: with the palm ``safety_distance`` above the object's top, the
    fingertips must reach down to ``grasp_fraction`` of the object's height (measured from its top).
    """
    return safety_distance + grasp_fraction * object_height


def bending_stress(force_per_finger: float, length: float, width: float, thickness: float) -> float:
    """Root bending stress of a cantilever finger with a tip load: sigma = 6 F L / (b h^2)  [Pa]."""
    return 6.0 * force_per_finger * length / (width * thickness**2)


def max_length_for_stress(
    force_per_finger: float, allowable_stress: float, width: float, thickness: float
) -> float:
    """Longest finger whose root bending stress stays within ``allowable_stress``."""
    return allowable_stress * width * thickness**2 / (6.0 * force_per_finger)


def max_force_for_stress(length: float, allowable_stress: float, width: float, thickness: float) -> float:
    """Largest total clamping force (F = 2 x per-finger tip load) whose root bending stress at finger
    length ``length`` stays within ``allowable_stress``: F <= 2 sigma b h^2 / (6 L)."""
    if length <= 0:
        raise ValueError(f"length={length!r} must be positive")
    return 2.0 * allowable_stress * width * thickness**2 / (6.0 * length)


def damage_force_limit(damage_force: float) -> float:
    """An object's damage threshold bounds the total clamping force directly."""
    return damage_force


def cantilever_stiffness(elastic_modulus: float, width: float, thickness: float, length: float) -> float:
    """Tip stiffness of a rectangular cantilever: k = 3 E I / L^3 with I = b h^3 / 12  [N/m]."""
    inertia = width * thickness**3 / 12.0
    return 3.0 * elastic_modulus * inertia / length**3


def hertz_sphere_plane(force: float, radius: float, e1: float, nu1: float, e2: float, nu2: float) -> tuple[float, float]:
    """Hertz sphere-plane contact: (contact radius a [m], peak pressure p0 [Pa]) for normal force F."""
    e_star = 1.0 / ((1 - nu1**2) / e1 + (1 - nu2**2) / e2)
    a = (3.0 * force * radius / (4.0 * e_star)) ** (1.0 / 3.0)
    p0 = 3.0 * force / (2.0 * math.pi * a**2)
    return a, p0


def equivalent_modulus(e1: float, nu1: float, e2: float, nu2: float) -> float:
    """Hertz equivalent modulus of two elastic bodies: 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2  [Pa]."""
    return 1.0 / ((1 - nu1**2) / e1 + (1 - nu2**2) / e2)


def hertz_peak_pressure(force: float, radius: float, e_star: float) -> float:
    """Hertz sphere-plane peak pressure p0 = 3 F / (2 pi a^2), a = (3 F R / (4 E*))^(1/3)  [Pa]."""
    a = (3.0 * force * radius / (4.0 * e_star)) ** (1.0 / 3.0)
    return 3.0 * force / (2.0 * math.pi * a**2)


def ellipsoid_contact_radius(size_x: float, size_y: float, size_z: float) -> float:
    """Equivalent radius R = sqrt(R1 R2) of an ellipsoid touched at the end of its y semi-axis [m].

    With semi-axes a, b, c = size / 2 along x, y, z, the principal radii of curvature at (0, b, 0)
    are R1 = c^2 / b (in the y-z plane) and R2 = a^2 / b (in the x-y plane), so R = a c / b.
    """
    a, b, c = size_x / 2.0, size_y / 2.0, size_z / 2.0
    return math.sqrt((c**2 / b) * (a**2 / b))


def tip_deflection(force_per_finger: float, length: float, elastic_modulus: float, width: float, thickness: float) -> float:
    """Tip deflection of a rectangular cantilever finger under a tip load: delta = F / k  [m]."""
    return force_per_finger / cantilever_stiffness(elastic_modulus, width, thickness, length)


def max_length_for_deflection(
    force_per_finger: float, elastic_modulus: float, width: float, thickness: float, tolerance: float
) -> float:
    """Longest finger whose tip deflection F L^3 / (3 E I) stays within ``tolerance``:
    L <= (3 E I tolerance / F)^(1/3) with I = b h^3 / 12  [m]."""
    if force_per_finger <= 0:
        raise ValueError(f"force_per_finger={force_per_finger!r} must be positive")
    inertia = width * thickness**3 / 12.0
    return (3.0 * elastic_modulus * inertia * tolerance / force_per_finger) ** (1.0 / 3.0)


def max_force_for_deflection(
    length: float, elastic_modulus: float, width: float, thickness: float, tolerance: float
) -> float:
    """Largest total clamping force (2 x per-finger tip load) whose tip deflection at finger length
    ``length`` stays within ``tolerance``: F <= 2 k tolerance, k = 3 E I / L^3  [N]."""
    if length <= 0:
        raise ValueError(f"length={length!r} must be positive")
    return 2.0 * cantilever_stiffness(elastic_modulus, width, thickness, length) * tolerance


def friction_moment_capacity(friction: float, force: float, pad_width: float) -> float:
    """Largest friction moment both jaws resist about the jaw axis (paper eq. 4, M_f = sum mu Fn r_i).

    Each jaw presses with Fn = F / 2 on a contact patch taken as a disc of diameter ``pad_width``
    under uniform pressure; its torsional friction is (2/3) mu Fn (X / 2), so for both jaws
    M_f = mu F X / 3  [N m].
    """
    return friction * force * pad_width / 3.0


def min_force_for_overturning(
    mass: float, accel: float, offset: float, safety: float, friction: float, pad_width: float
) -> float:
    """Least total clamping force whose friction moment resists the overturning moment of a
    horizontal acceleration ``accel`` acting on the object's centre of mass ``offset`` below the
    jaws' contact centroid, with a safety factor: mu F X / 3 >= s m a e, so
    F >= 3 s m a e / (mu X)  [N]."""
    if friction <= 0 or pad_width <= 0:
        raise ValueError(f"friction={friction!r} and pad_width={pad_width!r} must be positive")
    return 3.0 * safety * mass * accel * offset / (friction * pad_width)


def min_friction_for_overturning(
    mass: float, accel: float, offset: float, safety: float, force: float, pad_width: float
) -> float:
    """The anti-overturning rule solved for the friction coefficient: mu >= 3 s m a e / (F X)."""
    if force <= 0 or pad_width <= 0:
        raise ValueError(f"force={force!r} and pad_width={pad_width!r} must be positive")
    return 3.0 * safety * mass * accel * offset / (force * pad_width)


def prism_grasp_offset(object_height: float, grasp_fraction: float) -> float:
    """Vertical distance from the jaws' contact centroid down to the centre of mass of an object
    with vertical faces (box, cylinder, gear rim), the pads covering the top ``grasp_fraction`` of
    its height: e = H (1 - f) / 2  [m]."""
    return object_height * (1.0 - grasp_fraction) / 2.0


def equator_grasp_offset(object_height: float) -> float:
    """A convex round object (ellipsoid) is touched at its equator, level with its centre of mass
    whatever its height: e = 0  [m]."""
    return 0.0 * object_height


def max_force_for_pressure(damage_pressure: float, radius: float, e_star: float) -> float:
    """Largest total clamping force (two jaws, Fn = F / 2 each) whose Hertz sphere-plane peak
    pressure stays within ``damage_pressure``. From p0^3 = 6 Fn E*^2 / (pi^3 R^2):
    F <= 2 pi^3 R^2 p^3 / (6 E*^2)  [N]."""
    return 2.0 * math.pi**3 * radius**2 * damage_pressure**3 / (6.0 * e_star**2)


def series_stiffness(*stiffnesses: float) -> float:
    """Stiffness of springs in series: 1 / sum(1 / k_i)  [N/m]."""
    if not stiffnesses or any(k <= 0 for k in stiffnesses):
        raise ValueError(f"stiffnesses={stiffnesses!r} must be positive")
    return 1.0 / sum(1.0 / k for k in stiffnesses)


def pad_stiffness(elastic_modulus: float, area: float, thickness: float) -> float:
    """Normal stiffness of an elastic pad layer pressed over ``area``: k = E A / t  [N/m]."""
    return elastic_modulus * area / thickness


def finger_stiffness(
    elastic_modulus: float, width: float, thickness: float, length: float, pad: float | None = None
) -> float:
    """A finger's stiffness at its pad: the cantilever 3 E I / L^3 in series with the pad (if any)."""
    beam = cantilever_stiffness(elastic_modulus, width, thickness, length)
    return beam if pad is None else series_stiffness(beam, pad)


def finger_mass(density: float, length: float, width: float, thickness: float) -> float:
    """Mass of one rectangular finger: rho L b h  [kg]."""
    return density * length * width * thickness


def closing_time(stroke: float, object_width: float, speed: float) -> float:
    """Time for both fingers, each moving at ``speed``, to close from the full stroke onto an
    object of ``object_width``: (S - w) / (2 v)  [s] (0 when the object does not fit)."""
    return max(stroke - object_width, 0.0) / (2.0 * speed)
