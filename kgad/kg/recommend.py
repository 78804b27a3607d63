"""Recommendation: a design inside its own bounds, with each value's source.

Recorded design experience is preferred, then the best pad material's friction and the graph's
recommendation margins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import rdflib
from rdflib.term import Identifier, URIRef

from kgad.design import PARAMETERS, Bound, Design
from kgad.kg.entities import gripper_constants, gripper_node
from kgad.kg.experience import recorded
from kgad.kg.graph import KGAD, GraphError, curie, number, where
from kgad.kg.rules import Context, context, design_bounds, parameter_bound


def _required(graph: rdflib.Graph, subject: Identifier, prop: URIRef) -> float:
    value = number(graph, subject, prop)
    assert value is not None
    return value


def _target(ctx: Context, parameter: str, bound: Bound, preferred: float | None) -> float:
    """Lower bound plus the parameter's margin (or the preferred value), kept inside the bound."""
    g, param = ctx.graph, ctx.parameters[parameter]
    if preferred is not None:
        value = preferred
    else:
        margin = number(g, param, KGAD.recommendationMargin, required=False)
        factor = number(g, param, KGAD.recommendationFactor, required=False)
        value = bound.lower * (1.0 if factor is None else factor) + (0.0 if margin is None else margin)
    if value >= bound.upper:
        # stay a hair inside the upper end so a mutually dependent bound does not round it out
        value = bound.upper - abs(bound.upper) * 1e-9
    return max(value, bound.lower)


@dataclass(frozen=True)
class Recommendation:
    """A recommended design and, per parameter, where its value came from."""

    design: Design
    #: per parameter: "rules", "pad material <name>", or "experience <node> (reward r, runs ...)"
    sources: dict[str, str]
    #: per parameter with recorded experience: the experience node's curie
    experience: dict[str, str]


def recommend(
    graph: rdflib.Graph, name: str, *, use_experience: bool = True, algorithm: str | None = None, min_frames: int = 0
) -> Design:
    """A design whose every parameter lies inside its own :func:`design_bounds` (see :func:`recommendation`)."""
    return recommendation(graph, name, use_experience=use_experience, algorithm=algorithm, min_frames=min_frames).design


def recommendation(
    graph: rdflib.Graph, name: str, *, use_experience: bool = True, algorithm: str | None = None, min_frames: int = 0
) -> Recommendation:
    """A design whose every parameter lies inside its own :func:`design_bounds`, with its sources.

    Recorded design experience (``kgad:DesignExperience``, written back from experiments) is
    preferred: the most recent optimum per parameter among the experience of ``algorithm`` (None:
    any) whose runs trained at least ``min_frames`` frames, kept inside its bound. Otherwise: friction
    is the best pad material's coefficient against the object's material (else the parameter's
    typical value); stroke and length are their lower bounds plus the graph's
    ``kgad:recommendationMargin``; force is its lower bound times ``kgad:recommendationFactor``.
    The finger section and density come from the gripper and its finger material. Each value is
    kept inside its bound, and the four are re-bounded until they agree.
    """
    ctx = context(graph, name)
    pad = ctx.best_pad
    friction = pad[1] if pad is not None else _required(graph, ctx.parameters["friction"], KGAD.typicalValue)
    preferred = {"friction": friction}
    sources = dict.fromkeys(PARAMETERS, "rules")
    sources["friction"] = f"pad material {pad[0]}" if pad is not None else "typical value"
    experience: dict[str, str] = {}
    if use_experience:
        for parameter, (exp_node, value, reward) in recorded(
            graph, name, algorithm=algorithm, min_frames=min_frames
        ).items():
            preferred[parameter] = value
            experience[parameter] = curie(graph, exp_node)
            sources[parameter] = f"experience {curie(graph, exp_node)} (reward {reward:.4g})"
    values = {p: _required(graph, ctx.parameters[p], KGAD.typicalMin) for p in PARAMETERS}
    values["friction"] = friction
    for _ in range(50):
        previous = dict(values)
        for p in ("stroke", "force", "length", "friction"):
            bound = parameter_bound(ctx, p, {q: v for q, v in values.items() if q != p})
            values[p] = _target(ctx, p, bound, preferred.get(p))
        if all(math.isclose(values[p], previous[p], rel_tol=1e-12) for p in PARAMETERS):
            break
    constants = gripper_constants(graph)
    if "finger_density" not in constants:
        gripper = gripper_node(graph)
        raise GraphError(
            f"{where(graph)}: the finger material of {curie(graph, gripper)} states no kgad:density "
            "(or the gripper has no kgad:fingerMaterial)"
        )
    design = Design(
        **values,
        finger_width=constants["finger_width"],
        finger_thickness=constants["finger_thickness"],
        finger_density=constants["finger_density"],
    )
    for bound in design_bounds(graph, name, design).values():
        if not bound.contains(getattr(design, bound.parameter)):
            _raise_infeasible(graph, name, bound, getattr(design, bound.parameter))
    for parameter in experience:
        if not math.isclose(getattr(design, parameter), preferred[parameter], rel_tol=1e-9):
            sources[parameter] += f", moved into its bounds from {preferred[parameter]:.6g}"
    return Recommendation(design, sources, experience)


def _raise_infeasible(graph: rdflib.Graph, name: str, bound: Bound, value: float | None = None) -> None:
    try:
        bound.check(bound.lower if value is None else value)
    except ValueError as exc:
        raise GraphError(f"{where(graph)}: no consistent design for {name!r}: {exc}") from exc
    raise GraphError(
        f"{where(graph)}: no consistent design for {name!r} ({bound.parameter} did not converge)"
    )
