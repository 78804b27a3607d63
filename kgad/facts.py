"""The graph's facts as value types: the gripper's hardware, an object, its contact model, a grasp strategy.

They come from the knowledge graph (:mod:`kgad.kg`) and reach the simulation and the reward
unchanged; nothing here reads a config or imports torch or pybullet.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal


@dataclass(frozen=True)
class GripperFacts:
    """Facts of the gripper hardware that the simulation and the design cost need, beyond the
    :class:`Design`. They come from the knowledge graph's gripper node in both arms of an
    ablation (they describe the hardware being simulated, not knowledge that guides the design).

    Attributes:
        finger_modulus: elastic modulus E of the finger material [Pa].
        deflection_tolerance: largest admissible finger tip deflection [m].
        closing_speed: speed of each finger when the screw drive closes or opens [m/s].
        pad_thickness: thickness of the elastomer pad on each finger's inner face [m].
        pad_stiffness: normal stiffness of one finger's pad, E_pad A / t_pad [N/m], or None for a
            rigid pad (then the finger's beam stiffness alone is its compliance).
    """

    finger_modulus: float
    deflection_tolerance: float
    closing_speed: float
    pad_thickness: float
    pad_stiffness: float | None = None

    def __post_init__(self) -> None:
        for name in ("finger_modulus", "deflection_tolerance", "closing_speed", "pad_thickness", "pad_stiffness"):
            value = getattr(self, name)
            if value is None and name == "pad_stiffness":
                continue
            if not isinstance(value, int | float) or not math.isfinite(value) or not value > 0:
                raise ValueError(f"gripper fact {name}={value!r} is not allowed: it must be a positive number")

    def as_dict(self) -> dict[str, float | None]:
        return asdict(self)


Shape = Literal["box", "ellipsoid", "cylinder", "gear"]


@dataclass(frozen=True)
class ContactModel:
    """Hertz sphere-plane contact between a pad and an object (paper section 2.2, eq. 5).

    Attributes:
        radius: equivalent radius of curvature of the object at the grasp [m].
        e_star: equivalent elastic modulus of the pad-object pair [Pa].
        damage_pressure: peak contact pressure above which the object is damaged [Pa], or None.
    """

    radius: float
    e_star: float
    damage_pressure: float | None = None


@dataclass(frozen=True)
class ObjectSpec:
    """A graspable object, as resting on the table.

    Attributes:
        id: its identifier in the knowledge graph (the local name, e.g. ``"Cube"``).
        shape: collision primitive used by the simulation.
        size: full extents (x, y, z) as it rests on the table [m]; the jaws close along y.
        mass: [kg].
        damage_force: total clamping force above which the object is damaged [N], or None.
        material: identifier of its material in the graph.
        teeth: number of teeth (shape "gear"; the tip circle is the size in x and y), else 0.
        tooth_height: tooth height, tip to root (shape "gear") [m], else 0.
        contact: the Hertz contact model of the pad against this object, or None.
    """

    id: str
    shape: Shape
    size: tuple[float, float, float]
    mass: float
    damage_force: float | None = None
    material: str = ""
    teeth: int = 0
    tooth_height: float = 0.0
    contact: ContactModel | None = None

    @property
    def grasp_width(self) -> float:
        """Extent across the jaws (along y) [m]."""
        return self.size[1]

    @property
    def height(self) -> float:
        """Resting height [m]."""
        return self.size[2]


#: The phases of a grasp, in order (the base controller's phase machine, kgad.envs.scripted). A
#: grasp strategy lifts and holds (the first :data:`LIFT_PHASES`) or picks and places (all).
GRASP_PHASES: tuple[str, ...] = ("align", "descend", "close", "lift", "carry", "lower", "release", "retreat")
LIFT_PHASES = 4


@dataclass(frozen=True)
class GraspStrategy:
    """How to grasp an object, as the knowledge graph states it (a ``kgad:GraspStrategy``: its
    phases, each with its settings; see :func:`kgad.kg.grasp_strategy`). The base controller of
    the ``action_prior`` mechanism and the scripted probe follow it
    (:class:`kgad.envs.scripted.ScriptedGrasp`). Where the geometry decides (the grasp height
    from the object's and the finger's sizes, the jaw alignment from the object's shape), the
    settings say how.

    Attributes:
        phases: the phase names in order: :data:`GRASP_PHASES`, or its first
            :data:`LIFT_PHASES` for lift and hold.
        gain: proportional gain of every motion phase on the TCP position error (fraction of the
            error per control step).
        tolerance: position error that ends a motion phase [m].
        yaw_tolerance: jaw alignment error that ends the align phase [rad].
        min_tip_height: lowest fingertip height above the table the descent aims for [m].
        palm_clearance: distance the palm keeps from the object's top, for a finger too short to
            reach :attr:`min_tip_height` [m].
        squeeze_steps: control steps with both pads on the object before the lift.
        lift_speed: largest lift, carry and lower speed as a fraction of the full TCP step.
        lift_ramp: control steps over which that speed ramps up from 0 (a gentle start).
        touchdown_speed: speed limit (fraction of the full step) of the last 2 cm of lowering.
        release_steps: control steps the jaws open before the retreat.
        retreat_height: how far the gripper withdraws upward after the release [m].
    """

    phases: tuple[str, ...]
    gain: float
    tolerance: float
    yaw_tolerance: float
    min_tip_height: float
    palm_clearance: float
    squeeze_steps: int
    lift_speed: float
    lift_ramp: int
    touchdown_speed: float
    release_steps: int
    retreat_height: float

    def __post_init__(self) -> None:
        allowed = (GRASP_PHASES[:LIFT_PHASES], GRASP_PHASES)
        if tuple(self.phases) not in allowed:
            raise ValueError(
                f"grasp strategy phases {', '.join(self.phases) or '(none)'} are not allowed: "
                f"either {', '.join(allowed[0])} (lift and hold) or {', '.join(allowed[1])} (pick and place)"
            )
        for name in ("gain", "tolerance", "yaw_tolerance", "lift_speed", "touchdown_speed"):
            value = getattr(self, name)
            if not math.isfinite(value) or not value > 0:
                raise ValueError(f"grasp strategy {name}={value!r} is not allowed: it must be positive")
        for name in ("min_tip_height", "palm_clearance", "retreat_height"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"grasp strategy {name}={value!r} is not allowed: it must be >= 0 [m]")
        for name in ("squeeze_steps", "lift_ramp", "release_steps"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ValueError(f"grasp strategy {name}={value!r} is not allowed: it must be an integer >= 1")

    @property
    def place(self) -> bool:
        """Whether the strategy carries the object to the target and places it."""
        return len(self.phases) == len(GRASP_PHASES)

    @classmethod
    def settings(cls) -> tuple[str, ...]:
        """The names a graph's strategy settings may state (every field but ``phases``)."""
        return tuple(f for f in cls.__dataclass_fields__ if f != "phases")
