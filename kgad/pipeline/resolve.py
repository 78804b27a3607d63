"""Design resolution: from a cell's config to the Design it evaluates, with where each value came from.

Two knowledge mechanisms act here, each switched alone (``kg_prior.bounds``, ``kg_prior.fixed``):
*fixed*: the graph recommends every parameter's value (else the generic defaults of
``conf/config.yaml``); *bounds*: the graph's rules give each parameter's feasible range given the
others (else the generic ranges); with *bounds* alone, a generic default outside its graph range
is moved to the range's nearest end (:func:`project_defaults`). kg_prior=on sets both,
kg_prior=off neither.
``design.*`` pins a value; ``parameter.value`` or ``parameter.bin`` places the swept one.
Every value is checked against its feasible range; a refused value names the range and the constraint.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from kgad import kg
from kgad.design import PARAMETERS, Bound, Design, DesignError, bin_centre
from kgad.facts import GripperFacts, ObjectSpec

if TYPE_CHECKING:
    from kgad.pipeline.config import Config


@dataclass(frozen=True)
class Resolution:
    """The outcome of resolving a cell's design."""

    design: Design
    sources: dict[str, str]  #: per parameter: "graph", "default", "override" or "bin k/n".
    bounds: dict[str, Bound]  #: each parameter's feasible range given the others of `design`.
    swept: str  #: the parameter this cell varies.
    spec: ObjectSpec  #: the task's object as the graph describes it.
    facts: GripperFacts  #: the gripper hardware's facts from the graph (the same in both arms).

    def as_dict(self) -> dict[str, object]:
        return {
            "design": self.design.as_dict(),
            "sources": dict(self.sources),
            "swept": self.swept,
            "object": self.spec.id,
            "gripper_facts": self.facts.as_dict(),
            "bounds": {name: b.as_dict() for name, b in self.bounds.items()},
        }


def generic_bounds(generic: Mapping[str, Mapping[str, float]], design: Design) -> dict[str, Bound]:
    """The generic (graph-free) range of each parameter."""
    given = design.as_dict()
    return {
        name: Bound(
            name,
            float(generic[name]["lower"]),
            float(generic[name]["upper"]),
            f"generic range of {name} (conf generic.{name}.lower)",
            f"generic range of {name} (conf generic.{name}.upper)",
            {k: given[k] for k in PARAMETERS if k != name},
        )
        for name in PARAMETERS
    }


def resolve_design(
    *,
    task: str,
    swept: str,
    n_bins: int = 10,
    bin: int | None = None,
    value: float | None = None,
    pinned: Mapping[str, float | None] | None = None,
    kg_bounds: bool = True,
    kg_fixed: bool = True,
    generic: Mapping[str, Mapping[str, float]] | None = None,
    graph_path: str | None = None,
    strict: bool = True,
    use_experience: bool = True,
    algorithm: str | None = None,
    min_frames: int = 0,
) -> Resolution:
    """Resolve the design of one cell; raise DesignError naming any value outside its range.

    With ``strict=False`` (the probe: checking what the physics does with any design) values
    outside their ranges are kept; :func:`violations` lists them. ``kg_bounds`` and ``kg_fixed``
    are the two mechanisms of the module docstring. With ``kg_fixed``, the graph's recorded
    experience is used if ``use_experience``, and only that of ``algorithm`` whose runs trained
    at least ``min_frames`` frames.
    """
    if swept not in PARAMETERS:
        raise DesignError(f"parameter.name={swept!r} is not allowed; allowed: {', '.join(PARAMETERS)}")
    graph = kg.load_graph(graph_path)
    obj = kg.object_spec(graph, task)
    pins = {k: float(v) for k, v in (pinned or {}).items() if v is not None}
    unknown = set(pins) - set(PARAMETERS)
    if unknown:
        raise DesignError(f"design.{sorted(unknown)[0]} is not a design parameter; allowed: {', '.join(PARAMETERS)}")

    if not (kg_bounds and kg_fixed) and generic is None:
        raise DesignError("kg_prior.bounds=false or kg_prior.fixed=false needs the generic ranges (conf `generic`)")
    if kg_fixed:
        rec = kg.recommendation(graph, task, use_experience=use_experience, algorithm=algorithm, min_frames=min_frames)
        base = rec.design
        sources = {p: f"graph experience {rec.experience[p]}" if p in rec.experience else "graph" for p in PARAMETERS}
    else:
        assert generic is not None
        consts = kg.gripper_constants(graph)
        base = Design(
            **{name: float(generic[name]["default"]) for name in PARAMETERS},
            finger_width=consts["finger_width"],
            finger_thickness=consts["finger_thickness"],
            finger_density=consts.get("finger_density", Design.finger_density),
        )
        sources = dict.fromkeys(PARAMETERS, "default")
    design = base.replace(**pins)
    sources.update(dict.fromkeys(pins, "override"))

    def ranges(d: Design) -> dict[str, Bound]:
        return kg.design_bounds(graph, task, d) if kg_bounds else generic_bounds(generic or {}, d)

    if kg_bounds and not kg_fixed:
        # bounds alone: the generic defaults are moved into the graph's feasible ranges (a value
        # the graph's rules forbid is not simulated as if nobody knew); pins and the swept
        # value or bin are the user's and are checked, never moved
        placed = {swept} if value is not None or bin is not None else set()
        design = project_defaults(design, sources, ranges, [p for p in PARAMETERS if sources[p] == "default"
                                                            and p not in placed])

    # Place the swept parameter within its range given the others.
    swept_range = ranges(design)[swept]
    if value is not None:
        if strict or not value > 0:
            _check(swept_range, float(value), key=f"parameter.value (design.{swept})")
        design, sources[swept] = design.replace(**{swept: float(value)}), "override"
    elif bin is not None and swept not in pins:
        if swept_range.empty:
            _check(swept_range, getattr(design, swept))
        centre = bin_centre(swept_range.lower, swept_range.upper, n_bins, bin)
        design, sources[swept] = design.replace(**{swept: centre}), f"bin {bin}/{n_bins}"

    bounds = ranges(design)
    if strict:
        # The pinned values first (a pinned value out of its range makes the others' ranges empty:
        # name the cause, not a victim), then the swept value, then the rest, each against its
        # range given the others.
        order = [*sorted(pins, key=PARAMETERS.index), swept, *PARAMETERS]
        for name in dict.fromkeys(order):
            _check(bounds[name], getattr(design, name), key=f"design.{name}" if name in pins else "")
    facts = kg.gripper_facts(graph, task)
    return Resolution(design=design, sources=sources, bounds=bounds, swept=swept, spec=obj, facts=facts)


#: Passes of :func:`project_defaults` (each parameter's range depends on the others).
PROJECTION_PASSES = 4


def project_defaults(
    design: Design, sources: dict[str, str], ranges: Callable[[Design], dict[str, Bound]], names: list[str]
) -> Design:
    """``design`` with each of ``names`` clipped into its feasible range given the others, in
    turn, until nothing moves (at most :data:`PROJECTION_PASSES` passes); ``sources`` records each
    move. An empty range is left for the check to refuse."""
    for _ in range(PROJECTION_PASSES):
        moved = False
        for name in names:
            bound, old = ranges(design)[name], getattr(design, name)
            if bound.empty or bound.lower <= old <= bound.upper:
                continue
            end, why = (bound.lower, bound.lower_constraint) if old < bound.lower else (bound.upper, bound.upper_constraint)
            design, moved = design.replace(**{name: end}), True
            sources[name] = f"default {old:.6g} moved into the graph's range ({why})"
        if not moved:
            break
    return design


def violations(res: Resolution) -> list[str]:
    """The messages of every design value outside its feasible range (empty when feasible)."""
    out = []
    for name, bound in res.bounds.items():
        try:
            bound.check(getattr(res.design, name))
        except ValueError as err:
            out.append(str(err))
    return out


def _check(bound: Bound, value: float, key: str = "") -> None:
    """``bound.check(value)`` as a DesignError, prefixed with the config ``key`` that set the value."""
    try:
        bound.check(value)
    except ValueError as err:
        raise DesignError(f"{key}: {err}" if key else str(err)) from None


def resolve_cell(cfg: Config, strict: bool = True) -> Resolution:
    """The design of the cell ``cfg`` describes (see :func:`resolve_design`)."""
    return resolve_design(
        task=cfg.task.object,
        swept=cfg.parameter.name,
        n_bins=cfg.parameter.n_bins,
        bin=cfg.parameter.bin,
        value=cfg.parameter.value,
        pinned=dataclasses.asdict(cfg.design),
        kg_bounds=cfg.kg_prior.bounds,
        kg_fixed=cfg.kg_prior.fixed,
        generic=dataclasses.asdict(cfg.generic),
        graph_path=cfg.kg_prior.graph,
        strict=strict,
        use_experience=cfg.kg_prior.experience,
        algorithm=cfg.algo.name,
        min_frames=cfg.budget.total_frames,
    )
