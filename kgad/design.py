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


class DesignError(ValueError):
    """A design value that cannot be: outside its feasible range, an empty range, a bin that does not exist."""


def check_value(name: str, value: object) -> None:
    """Refuse a design value that is not a positive finite number (``design.<name>``, SI units)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or not value > 0:
        raise ValueError(f"design.{name}={value!r} is not allowed: it must be a positive finite number in SI units")


def check_bin(n_bins: int, index: int | None) -> None:
    """Refuse a bin that the parameter's ``n_bins`` equal bins do not have (``index`` None: only ``n_bins``)."""
    if n_bins < 1:
        raise DesignError(f"parameter.n_bins={n_bins} is not allowed: it must be at least 1")
    if index is not None and not 0 <= index < n_bins:
        raise DesignError(f"parameter.bin={index} is not allowed: it must be in [0, {n_bins - 1}] "
                          f"(bins 0..{n_bins - 1} of parameter.n_bins={n_bins}) or null")


def bin_centre(lower: float, upper: float, n_bins: int, index: int) -> float:
    """Centre of bin ``index`` of ``n_bins`` equal bins over [lower, upper]."""
    check_bin(n_bins, index)
    return lower + (index + 0.5) * (upper - lower) / n_bins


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
            check_value(name, getattr(self, name))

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
