"""A gripper design and a parameter's feasible bound: the values a cell is about.

A :class:`Design` is what a sweep cell evaluates: the four design parameters of the two-finger
translational gripper. Nothing here reads a config or imports torch or pybullet.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

#: The design parameters a cell can sweep, in a fixed order.
PARAMETERS: tuple[str, ...] = ("length", "force", "friction", "stroke")

#: SI unit of each design parameter.
UNITS: dict[str, str] = {"length": "m", "force": "N", "friction": "1", "stroke": "m"}


@dataclass(frozen=True)
class Design:
    """One gripper design.

    Attributes:
        length: finger length L, palm to fingertip [m].
        force: maximum gripper force F [N]: the *total* clamping force, the sum of both jaws'
            normal forces, so the friction capacity against a load is ``friction * force``.
        friction: effective pad-object Coulomb friction coefficient mu [-].
        stroke: stroke S, the maximum opening between the two fingers' inner faces [m].
        finger_width: finger width X, across the finger, perpendicular to the closing axis [m].
        finger_thickness: finger thickness h, along the closing axis [m].
        finger_density: density of the finger material [kg/m^3]; masses and inertias follow from
            it and the geometry.
    """

    length: float
    force: float
    friction: float
    stroke: float
    finger_width: float = 0.02
    finger_thickness: float = 0.01
    finger_density: float = 2700.0

    def __post_init__(self) -> None:
        for name in (*PARAMETERS, "finger_width", "finger_thickness", "finger_density"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or not math.isfinite(value) or not value > 0:
                raise ValueError(f"design.{name}={value!r} is not allowed: it must be a positive finite number")

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def replace(self, **changes: float) -> Design:
        return Design(**{**self.as_dict(), **changes})


@dataclass(frozen=True)
class Bound:
    """A feasible interval of one design parameter, with the constraint that sets each end."""

    parameter: str
    lower: float
    upper: float
    lower_constraint: str
    upper_constraint: str
    given: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.parameter not in PARAMETERS:
            raise ValueError(f"unknown design parameter {self.parameter!r}; allowed: {', '.join(PARAMETERS)}")

    @property
    def empty(self) -> bool:
        return self.lower > self.upper

    def contains(self, value: float) -> bool:
        return self.lower <= value <= self.upper

    def check(self, value: float) -> None:
        """Raise a ValueError naming the value, the interval and the binding constraint."""
        unit = "" if UNITS[self.parameter] == "1" else " " + UNITS[self.parameter]
        if self.empty:
            raise ValueError(
                f"{self.parameter}: no feasible value: lower bound {self.lower:.6g}{unit} "
                f"({self.lower_constraint}) exceeds upper bound {self.upper:.6g}{unit} ({self.upper_constraint})"
            )
        if value < self.lower:
            raise ValueError(
                f"{self.parameter}={value:.6g}{unit} is below the feasible range "
                f"[{self.lower:.6g}, {self.upper:.6g}]{unit}: bounded below by {self.lower_constraint}"
            )
        if value > self.upper:
            raise ValueError(
                f"{self.parameter}={value:.6g}{unit} is above the feasible range "
                f"[{self.lower:.6g}, {self.upper:.6g}]{unit}: bounded above by {self.upper_constraint}"
            )

    def as_dict(self) -> dict[str, object]:
        return asdict(self)
