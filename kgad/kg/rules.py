"""The rule engine: design-parameter bounds and derived quantities, from the graph's facts.

Bounds on the design parameters, and the derived quantities (the Hertz contact model), computed
from the graph's facts; the object descriptions and safety thresholds built on them.

Every physical number comes from the graph; the rule nodes name the formula that evaluates them.
Rule inputs are looked up (first hit) on the object, its material, the gripper, the gripper's
finger material, then the environment node(s); an input whose quantity is a design parameter is
taken from the values ``given`` by the caller.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import rdflib
from rdflib.term import Identifier, Literal, URIRef

from kgad import mechanics
from kgad.design import PARAMETERS, Bound, Design
from kgad.facts import ContactModel, ObjectSpec
from kgad.kg.entities import best_pad_friction, gripper_node, label, object_node, pad_node, parameter_nodes
from kgad.kg.graph import (
    KGAD,
    GraphError,
    curie,
    local_name,
    node,
    number,
    prepare,
    rows,
    text,
    values,
    where,
)

_SHAPES = ("box", "ellipsoid", "cylinder", "gear")

_ENVIRONMENTS = prepare("""SELECT DISTINCT ?e WHERE { ?e rdf:type/rdfs:subClassOf* kgad:Environment . }""")
_RULES = prepare(
    """SELECT ?rule ?side ?formula WHERE {
        ?rule a kgad:Rule ; kgad:output ?param ; kgad:side ?side ; kgad:formula ?formula .
    } ORDER BY ?rule"""
)
_REQUIREMENTS = prepare("""SELECT ?prop WHERE { ?rule kgad:requiresProperty ?prop . }""")
_SHAPE_REQUIREMENTS = prepare("""SELECT ?shape WHERE { ?rule kgad:requiresShape ?shape . }""")
_DERIVED_RULES = prepare(
    """SELECT ?rule ?formula WHERE {
        ?rule a kgad:Rule ; kgad:output ?quantity ; kgad:formula ?formula .
        FILTER NOT EXISTS { ?rule kgad:side ?side }
    } ORDER BY ?rule"""
)
_DERIVED_QUANTITIES = prepare("""SELECT ?q WHERE { ?q a kgad:DerivedQuantity . }""")
_LOOKUP_ON = prepare("""SELECT ?on WHERE { ?input kgad:lookUpOn ?on . }""")
_INPUTS = prepare(
    """SELECT ?input ?arg ?quantity WHERE {
        ?rule kgad:hasInput ?input . ?input kgad:argument ?arg ; kgad:quantity ?quantity .
    }"""
)


def _formula(graph: rdflib.Graph, rule: Identifier, name: str) -> Callable[..., float]:
    func = getattr(mechanics, name, None)
    if not name.startswith("_") and inspect.isfunction(func) and func.__module__ == mechanics.__name__:
        return func  # type: ignore[no-any-return]
    raise GraphError(f"{where(graph)}: rule {curie(graph, rule)} names unknown formula {name!r}")


# --- bounds ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Context:
    """What the rules for one object are evaluated against (see :func:`context`)."""

    graph: rdflib.Graph
    obj: URIRef
    chain: tuple[Identifier, ...]  # object, its material, gripper, finger material, environments
    parameters: dict[str, Identifier]  # name -> parameter node
    material: Identifier | None = None  # the object's material
    pad: Identifier | None = None  # the pad material a contact rule is evaluated for
    finger: Identifier | None = None  # the gripper's finger material
    best_pad: tuple[str, float] | None = None  # best_pad_friction(): (pad name, coefficient)

    @property
    def parameter_names(self) -> dict[Identifier, str]:
        return {v: k for k, v in self.parameters.items()}


def context(graph: rdflib.Graph, name: str) -> Context:
    """The rule context of object ``name``: its lookup chain, the parameters' nodes, the best pad."""
    obj = object_node(graph, name)
    gripper = gripper_node(graph)
    chain: list[Identifier] = [obj]
    material = node(graph, obj, KGAD.hasMaterial, required=False)
    chain.extend([material] if material is not None else [])
    chain.append(gripper)
    finger = node(graph, gripper, KGAD.fingerMaterial, required=False)
    chain.extend([finger] if finger is not None else [])
    chain.extend(row[0] for row in rows(graph, _ENVIRONMENTS))
    best = best_pad_friction(graph, name) if material is not None else None
    pad = pad_node(graph, best[0]) if best is not None else None  # contact rules use the best pad
    return Context(graph, obj, tuple(chain), parameter_nodes(graph), material, pad, finger, best)


def fact(ctx: Context, rule: Identifier, prop: URIRef, arg: str) -> float:
    """The first value of ``prop`` along the context's lookup chain; a GraphError naming ``rule`` if none."""
    for subject in ctx.chain:
        value = number(ctx.graph, subject, prop, required=False)
        if value is not None:
            return value
    g = ctx.graph
    raise GraphError(
        f"{where(g)}: rule {curie(g, rule)} needs {curie(g, prop)} (argument {arg!r}) for object "
        f"{curie(g, ctx.obj)}, but none of {', '.join(curie(g, s) for s in ctx.chain)} states it"
    )


def _applies(ctx: Context, rule: Identifier) -> bool:
    for (prop,) in rows(ctx.graph, _REQUIREMENTS, {"rule": rule}):
        if number(ctx.graph, ctx.obj, prop, required=False) is None:
            return False
    shapes = {str(row[0]) for row in rows(ctx.graph, _SHAPE_REQUIREMENTS, {"rule": rule})}
    return not shapes or text(ctx.graph, ctx.obj, KGAD.shape, required=False) in shapes


def _lookup_node(ctx: Context, rule: Identifier, on: Identifier, arg: str) -> Identifier:
    """The node a rule input names with ``kgad:lookUpOn``: a role (the object's material, the
    finger material, the selected pad material) or a node of the graph itself."""
    g = ctx.graph
    roles: dict[Identifier, tuple[Identifier | None, str, str]] = {  # role -> (node, what, why missing)
        KGAD.ObjectMaterial: (ctx.material, "the object's material", f"{curie(g, ctx.obj)} states no kgad:hasMaterial"),
        KGAD.FingerMaterial: (ctx.finger, "the finger material", f"{curie(g, gripper_node(g))} states no kgad:fingerMaterial"),
        KGAD.SelectedPad: (
            ctx.pad,
            f"a pad material for {curie(g, ctx.obj)}",
            "none was selected or found among the kgad:FrictionPair nodes",
        ),
    }
    if on not in roles:
        return on
    found, what, why = roles[on]
    if found is None:
        raise GraphError(f"{where(g)}: rule {curie(g, rule)} needs {what} (argument {arg!r}), but {why}")
    return found


def _input_value(
    ctx: Context, rule: Identifier, input_node: Identifier, arg: str, quantity: Identifier, depth: int
) -> float:
    g = ctx.graph
    if quantity in _derived_quantities(g):
        value = _derive(ctx, quantity, depth + 1)
        if value is None:
            raise GraphError(
                f"{where(g)}: rule {curie(g, rule)} needs {curie(g, quantity)} (argument {arg!r}), but no "
                f"rule for it applies to {curie(g, ctx.obj)}"
            )
        return value
    found = rows(g, _LOOKUP_ON, {"input": input_node})
    if not found:
        return fact(ctx, rule, quantity, arg)  # type: ignore[arg-type]
    on = _lookup_node(ctx, rule, found[0][0], arg)
    value = number(g, on, quantity, required=False)  # type: ignore[arg-type]
    if value is None:
        raise GraphError(
            f"{where(g)}: rule {curie(g, rule)} needs {curie(g, quantity)} (argument {arg!r}) on "
            f"{curie(g, on)}, which does not state it"
        )
    return value


def _evaluate(
    ctx: Context, rule: Identifier, formula: str, given: Mapping[str, float], depth: int = 0
) -> float:
    g = ctx.graph
    kwargs: dict[str, float] = {}
    for input_node, arg, quantity in rows(g, _INPUTS, {"rule": rule}):
        scale = number(g, input_node, KGAD.scale, required=False)
        parameter = ctx.parameter_names.get(quantity)
        if parameter is not None:
            if parameter not in given:
                raise ValueError(
                    f"rule {curie(g, rule)} needs the value of design parameter {parameter!r}; pass it in `given`"
                )
            value = float(given[parameter])
        else:
            value = _input_value(ctx, rule, input_node, str(arg), quantity, depth)
        kwargs[str(arg)] = value * (1.0 if scale is None else scale)
    func = _formula(g, rule, formula)
    try:
        result = float(func(**kwargs))
    except TypeError as exc:
        raise GraphError(f"{where(g)}: rule {curie(g, rule)} inputs do not fit {formula}(): {exc}") from exc
    if math.isnan(result):
        raise GraphError(f"{where(g)}: rule {curie(g, rule)} evaluated to NaN with {kwargs}")
    return result


def _constraint_name(graph: rdflib.Graph, subject: Identifier) -> str:
    return f"{label(graph, subject)} ({curie(graph, subject)})"


def parameter_bound(ctx: Context, parameter: str, given: Mapping[str, float]) -> Bound:
    """``parameter``'s typical range narrowed by every applicable rule, given the other parameters."""
    g = ctx.graph
    param = ctx.parameters[parameter]
    typical = f"typical range of {parameter} ({curie(g, param)})"
    lower, lower_name = number(g, param, KGAD.typicalMin), typical
    upper, upper_name = number(g, param, KGAD.typicalMax), typical
    assert lower is not None and upper is not None
    for rule, side, formula in rows(g, _RULES, {"param": param}):
        if str(side) not in ("lower", "upper"):
            raise GraphError(f"{where(g)}: rule {curie(g, rule)} kgad:side {str(side)!r} is not lower/upper")
        if not isinstance(formula, Literal):
            raise GraphError(
                f"{where(g)}: rule {curie(g, rule)} kgad:formula must be a literal function name"
            )
        if not _applies(ctx, rule):
            continue
        value = _evaluate(ctx, rule, str(formula), given)
        if str(side) == "lower" and value > lower:
            lower, lower_name = value, _constraint_name(g, rule)
        elif str(side) == "upper" and value < upper:
            upper, upper_name = value, _constraint_name(g, rule)
    used = {p: float(given[p]) for p in PARAMETERS if p != parameter and p in given}
    return Bound(parameter, float(lower), float(upper), lower_name, upper_name, used)


def feasible_bounds(graph: rdflib.Graph, name: str, parameter: str, given: Mapping[str, float]) -> Bound:
    """Feasible interval of ``parameter`` for object ``name`` given the other parameters' values."""
    if parameter not in PARAMETERS:
        raise ValueError(f"unknown design parameter {parameter!r}; allowed: {', '.join(PARAMETERS)}")
    others = {p: v for p, v in given.items() if p in PARAMETERS and p != parameter}
    return parameter_bound(context(graph, name), parameter, others)


def design_bounds(graph: rdflib.Graph, name: str, design: Design) -> dict[str, Bound]:
    """:func:`feasible_bounds` of each design parameter given the other three of ``design``."""
    ctx = context(graph, name)
    values = {p: float(getattr(design, p)) for p in PARAMETERS}
    return {p: parameter_bound(ctx, p, {q: v for q, v in values.items() if q != p}) for p in PARAMETERS}


# --- derived quantities: the Hertz contact model ----------------------------------------------

#: Rules deeper than this (a derived quantity needing a derived quantity ...) are a cycle.
_MAX_DEPTH = 8


def _derived_quantities(graph: rdflib.Graph) -> set[Identifier]:
    return {row[0] for row in rows(graph, _DERIVED_QUANTITIES)}


def _derive(ctx: Context, quantity: Identifier, depth: int = 0) -> float | None:
    """Evaluate the one rule (a kgad:Rule without kgad:side) whose output is the derived
    ``quantity`` and that applies to the object; None when none applies."""
    g = ctx.graph
    if depth > _MAX_DEPTH:
        raise GraphError(f"{where(g)}: rules for {curie(g, quantity)} depend on each other in a cycle")
    found = [(rule, f) for rule, f in rows(g, _DERIVED_RULES, {"quantity": quantity}) if _applies(ctx, rule)]
    if not found:
        return None
    if len(found) > 1:
        names = ", ".join(curie(g, rule) for rule, _ in found)
        raise GraphError(
            f"{where(g)}: {len(found)} rules for {curie(g, quantity)} apply to {curie(g, ctx.obj)} ({names}); expected one"
        )
    rule, formula = found[0]
    value = _evaluate(ctx, rule, str(formula), {}, depth)
    if not value >= 0:
        raise GraphError(
            f"{where(g)}: rule {curie(g, rule)} gave {curie(g, quantity)}={value}; it must not be negative"
        )
    return value


def contact_model(graph: rdflib.Graph, name: str, pad: str | None = None) -> ContactModel | None:
    """The Hertz contact model (paper eq. 5) of pad material ``pad`` against object ``name``.

    Only objects for which a rule of kgad:DamagePressure applies (those with a damage limit) have
    one; others give None. ``pad`` is a pad material's local name or label; by default the best
    pad for the object's material (:func:`best_pad_friction`, as :func:`recommend` uses). The
    radius (kgad:ContactRadius), the pad-object modulus (kgad:PadContactModulus) and the damage
    pressure are each evaluated from their rule nodes in the graph.
    """
    ctx = context(graph, name)
    damage = _derive(ctx, KGAD.DamagePressure)
    if damage is None:
        return None
    if pad is not None:
        ctx = dataclasses.replace(ctx, pad=pad_node(graph, pad))  # else the context's best pad
    radius, e_star = (_derive(ctx, q) for q in (KGAD.ContactRadius, KGAD.PadContactModulus))
    for quantity, value in ((KGAD.ContactRadius, radius), (KGAD.PadContactModulus, e_star)):
        if value is None:
            raise GraphError(
                f"{where(graph)}: {curie(graph, ctx.obj)} has a damage pressure but no rule for "
                f"{curie(graph, quantity)} applies to it"
            )
    assert radius is not None and e_star is not None
    return ContactModel(radius=radius, e_star=e_star, damage_pressure=damage)


# --- object descriptions and safety thresholds ------------------------------------------------


def object_spec(graph: rdflib.Graph, name: str) -> ObjectSpec:
    """The object ``name`` (case-insensitive local name or label) as an :class:`ObjectSpec`.

    A ``"gear"`` must state ``kgad:teeth`` (a positive integer) and ``kgad:toothHeight``; an
    object with a damage limit gets the :func:`contact_model` of its best pad material.
    """
    obj = object_node(graph, name)
    shape = text(graph, obj, KGAD.shape)
    if shape not in _SHAPES:
        raise GraphError(f"{where(graph)}: {curie(graph, obj)} kgad:shape {shape!r} is not one of {_SHAPES}")
    size = tuple(_positive(graph, obj, prop) for prop in (KGAD.sizeX, KGAD.sizeY, KGAD.sizeZ))
    material = node(graph, obj, KGAD.hasMaterial, required=False)
    teeth, tooth_height = (0, 0.0)
    if shape == "gear":
        if not values(graph, obj, KGAD.teeth):
            raise GraphError(f'{where(graph)}: {curie(graph, obj)} has kgad:shape "gear" but no kgad:teeth')
        teeth = _count(graph, obj, KGAD.teeth)
        tooth_height = _positive(graph, obj, KGAD.toothHeight)
    return ObjectSpec(
        id=local_name(obj),
        shape=shape,  # type: ignore[arg-type]
        size=size,  # type: ignore[arg-type]
        mass=_positive(graph, obj, KGAD.mass),
        damage_force=number(graph, obj, KGAD.damageForce, required=False),
        material=local_name(material) if material is not None else "",
        teeth=teeth,
        tooth_height=tooth_height,
        contact=contact_model(graph, name),
    )


def _count(graph: rdflib.Graph, subject: Identifier, prop: URIRef) -> int:
    value = _positive(graph, subject, prop)
    if not value.is_integer():
        raise GraphError(
            f"{where(graph)}: {curie(graph, subject)} {curie(graph, prop)}={value} must be a whole number"
        )
    return int(value)


def _positive(graph: rdflib.Graph, subject: Identifier, prop: URIRef) -> float:
    value = number(graph, subject, prop)
    assert value is not None
    if not value > 0:
        raise GraphError(
            f"{where(graph)}: {curie(graph, subject)} {curie(graph, prop)}={value} must be positive"
        )
    return value


def thresholds(graph: rdflib.Graph, name: str) -> dict[str, float]:
    """The task's safety thresholds from the graph: the object's damage force [N] and, where a
    contact model applies, its damage pressure [Pa] and the Hertz contact's radius and modulus
    with the recommended pad (empty for an object without a damage limit)."""
    obj = object_node(graph, name)
    out: dict[str, float] = {}
    damage = number(graph, obj, KGAD.damageForce, required=False)
    if damage is not None:
        out["damage_force"] = damage
    model = contact_model(graph, name)
    if model is not None:
        out.update(contact_radius=model.radius, contact_e_star=model.e_star)
        if model.damage_pressure is not None:
            out["damage_pressure"] = model.damage_pressure
    return out
