"""Bounds on the design parameters, and a recommended design, computed from the graph's facts.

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
from kgad.design import PARAMETERS, Bound, ContactModel, Design, GraspStrategy, GripperFacts, ObjectSpec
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

_OBJECTS = prepare("""SELECT DISTINCT ?obj WHERE { ?obj rdf:type/rdfs:subClassOf* kgad:GraspObject . }""")
_LABELS = prepare("""SELECT ?label WHERE { ?s rdfs:label ?label . }""")
_GRIPPERS = prepare(
    """SELECT DISTINCT ?g WHERE { ?g rdf:type/rdfs:subClassOf* kgad:TwoFingerTranslationalGripper . }"""
)
_ENVIRONMENTS = prepare("""SELECT DISTINCT ?e WHERE { ?e rdf:type/rdfs:subClassOf* kgad:Environment . }""")
_PARAMETERS = prepare(
    """SELECT ?param ?name WHERE { ?param a kgad:DesignParameter ; kgad:parameterName ?name . }"""
)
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
_PADS = prepare("""SELECT DISTINCT ?pad WHERE { ?pad rdf:type/rdfs:subClassOf* kgad:PadMaterial . }""")
_REWARD_WEIGHTS = prepare(
    """SELECT ?weight ?field WHERE {
        ?holder kgad:rewardProfile ?profile . ?profile kgad:weight ?weight . ?weight kgad:field ?field .
    } ORDER BY ?weight"""
)
_STRATEGIES = prepare(
    """SELECT ?strategy WHERE { ?holder kgad:graspStrategy ?strategy . } ORDER BY ?strategy"""
)
_STRATEGY_PHASES = prepare(
    """SELECT ?phase ?name ?order WHERE {
        ?strategy kgad:hasPhase ?phase . ?phase kgad:phaseName ?name ; kgad:phaseOrder ?order .
    } ORDER BY ?order"""
)
_PHASE_SETTINGS = prepare(
    """SELECT ?setting ?name WHERE { ?phase kgad:setting ?setting . ?setting kgad:settingName ?name . }
    ORDER BY ?setting"""
)
_INPUTS = prepare(
    """SELECT ?input ?arg ?quantity WHERE {
        ?rule kgad:hasInput ?input . ?input kgad:argument ?arg ; kgad:quantity ?quantity .
    }"""
)
_FRICTION_PAIRS = prepare(
    """SELECT ?pair ?pad WHERE {
        ?pair a kgad:FrictionPair ; kgad:padMaterial ?pad ; kgad:counterMaterial ?material .
    } ORDER BY ?pair"""
)

#: Gripper facts exposed by :func:`gripper_constants` (key -> property); the first two are required.
_CONSTANTS: dict[str, URIRef] = {
    "finger_width": KGAD.fingerWidth,
    "finger_thickness": KGAD.fingerThickness,
    "safety_factor": KGAD.safetyFactor,
    "design_acceleration": KGAD.designAcceleration,
    "clearance_per_side": KGAD.clearancePerSide,
    "palm_safety_distance": KGAD.palmSafetyDistance,
    "grasp_fraction": KGAD.graspFraction,
    "deflection_tolerance": KGAD.tipDeflectionTolerance,
    "closing_speed": KGAD.closingSpeed,
    "pad_thickness": KGAD.padThickness,
}
_FINGER_CONSTANTS: dict[str, URIRef] = {
    "finger_allowable_stress": KGAD.allowableStress,
    "finger_elastic_modulus": KGAD.elasticModulus,
    "finger_poisson_ratio": KGAD.poissonRatio,
    "finger_density": KGAD.density,
}


def _formula(graph: rdflib.Graph, rule: Identifier, name: str) -> Callable[..., float]:
    func = getattr(mechanics, name, None)
    if not name.startswith("_") and inspect.isfunction(func) and func.__module__ == mechanics.__name__:
        return func  # type: ignore[no-any-return]
    raise GraphError(f"{where(graph)}: rule {curie(graph, rule)} names unknown formula {name!r}")


# --- lookups ---------------------------------------------------------------------------------


def _objects(graph: rdflib.Graph) -> list[URIRef]:
    return sorted(row[0] for row in rows(graph, _OBJECTS) if isinstance(row[0], URIRef))


def task_names(graph: rdflib.Graph) -> list[str]:
    """Lowercase names of the objects the graph describes, sorted (e.g. ``["cube", "egg", "gear"]``)."""
    return sorted({local_name(obj).lower() for obj in _objects(graph)})


def _object_node(graph: rdflib.Graph, name: str) -> URIRef:
    wanted = name.strip().lower()
    for obj in _objects(graph):
        labels = {str(row[0]).lower() for row in rows(graph, _LABELS, {"s": obj})}
        if wanted == local_name(obj).lower() or wanted in labels:
            return obj
    raise ValueError(f"unknown task/object {name!r}; allowed: {', '.join(task_names(graph))}")


def _gripper(graph: rdflib.Graph) -> Identifier:
    found = [row[0] for row in rows(graph, _GRIPPERS)]
    if len(found) != 1:
        raise GraphError(
            f"{where(graph)}: expected exactly one kgad:TwoFingerTranslationalGripper, found {len(found)}"
        )
    return found[0]


def _parameters(graph: rdflib.Graph) -> dict[str, Identifier]:
    found = {str(row[1]): row[0] for row in rows(graph, _PARAMETERS)}
    missing = [p for p in PARAMETERS if p not in found]
    if missing:
        raise GraphError(
            f"{where(graph)}: no kgad:DesignParameter with kgad:parameterName {', '.join(missing)}"
        )
    return found


def _label(graph: rdflib.Graph, subject: Identifier) -> str:
    labels = [str(row[0]) for row in rows(graph, _LABELS, {"s": subject})]
    return min(labels) if labels else local_name(subject)


def object_spec(graph: rdflib.Graph, name: str) -> ObjectSpec:
    """The object ``name`` (case-insensitive local name or label) as an :class:`ObjectSpec`.

    A ``"gear"`` must state ``kgad:teeth`` (a positive integer) and ``kgad:toothHeight``; an
    object with a damage limit gets the :func:`contact_model` of its best pad material.
    """
    obj = _object_node(graph, name)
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


def gripper_constants(graph: rdflib.Graph) -> dict[str, float]:
    """The gripper's fixed facts: finger_width, finger_thickness [m] (required) and the others stated."""
    gripper = _gripper(graph)
    out: dict[str, float] = {}
    for key, prop in _CONSTANTS.items():
        value = number(graph, gripper, prop, required=key in ("finger_width", "finger_thickness"))
        if value is not None:
            out[key] = value
    finger = node(graph, gripper, KGAD.fingerMaterial, required=False)
    if finger is not None:
        for key, prop in _FINGER_CONSTANTS.items():
            value = number(graph, finger, prop, required=False)
            if value is not None:
                out[key] = value
    return out


def gripper_facts(graph: rdflib.Graph, name: str) -> GripperFacts:
    """The hardware facts the simulation of the gripper grasping object ``name`` needs.

    The finger material's modulus, the gripper's tip-deflection tolerance and closing speed are
    required; the pad's stiffness E_pad A / t_pad is that of the object's best pad material
    (:func:`best_pad_friction`, as :func:`recommend` uses) over a square patch of the finger width,
    with the gripper's kgad:padThickness; an object without a friction pair gets a rigid pad.
    """
    consts = gripper_constants(graph)
    gripper = _gripper(graph)
    missing = [
        f"{curie(graph, prop)} ({key})"
        for key, prop in (
            ("finger_elastic_modulus", KGAD.elasticModulus),
            ("deflection_tolerance", KGAD.tipDeflectionTolerance),
            ("closing_speed", KGAD.closingSpeed),
            ("pad_thickness", KGAD.padThickness),
        )
        if key not in consts
    ]
    if missing:
        raise GraphError(
            f"{where(graph)}: the gripper {curie(graph, gripper)} (or its kgad:fingerMaterial) must state "
            f"{', '.join(missing)} to be simulated"
        )
    pad: float | None = None
    best = best_pad_friction(graph, name)
    if best is not None:
        modulus = number(graph, _pad_node(graph, best[0]), KGAD.elasticModulus, required=False)
        if modulus is not None:
            width = consts["finger_width"]
            pad = mechanics.pad_stiffness(modulus, width * width, consts["pad_thickness"])
    return GripperFacts(
        finger_modulus=consts["finger_elastic_modulus"],
        deflection_tolerance=consts["deflection_tolerance"],
        closing_speed=consts["closing_speed"],
        pad_thickness=consts["pad_thickness"],
        pad_stiffness=pad,
    )


# --- bounds ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Context:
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


def _context(graph: rdflib.Graph, name: str) -> _Context:
    obj = _object_node(graph, name)
    gripper = _gripper(graph)
    chain: list[Identifier] = [obj]
    material = node(graph, obj, KGAD.hasMaterial, required=False)
    chain.extend([material] if material is not None else [])
    chain.append(gripper)
    finger = node(graph, gripper, KGAD.fingerMaterial, required=False)
    chain.extend([finger] if finger is not None else [])
    chain.extend(row[0] for row in rows(graph, _ENVIRONMENTS))
    best = best_pad_friction(graph, name) if material is not None else None
    pad = _pad_node(graph, best[0]) if best is not None else None  # contact rules use the best pad
    return _Context(graph, obj, tuple(chain), _parameters(graph), material, pad, finger, best)


def _fact(ctx: _Context, rule: Identifier, prop: URIRef, arg: str) -> float:
    for subject in ctx.chain:
        value = number(ctx.graph, subject, prop, required=False)
        if value is not None:
            return value
    g = ctx.graph
    raise GraphError(
        f"{where(g)}: rule {curie(g, rule)} needs {curie(g, prop)} (argument {arg!r}) for object "
        f"{curie(g, ctx.obj)}, but none of {', '.join(curie(g, s) for s in ctx.chain)} states it"
    )


def _applies(ctx: _Context, rule: Identifier) -> bool:
    for (prop,) in rows(ctx.graph, _REQUIREMENTS, {"rule": rule}):
        if number(ctx.graph, ctx.obj, prop, required=False) is None:
            return False
    shapes = {str(row[0]) for row in rows(ctx.graph, _SHAPE_REQUIREMENTS, {"rule": rule})}
    return not shapes or text(ctx.graph, ctx.obj, KGAD.shape, required=False) in shapes


def _lookup_node(ctx: _Context, rule: Identifier, on: Identifier, arg: str) -> Identifier:
    """The node a rule input names with ``kgad:lookUpOn``: a role (the object's material, the
    finger material, the selected pad material) or a node of the graph itself."""
    g = ctx.graph
    roles: dict[Identifier, tuple[Identifier | None, str, str]] = {  # role -> (node, what, why missing)
        KGAD.ObjectMaterial: (ctx.material, "the object's material", f"{curie(g, ctx.obj)} states no kgad:hasMaterial"),
        KGAD.FingerMaterial: (ctx.finger, "the finger material", f"{curie(g, _gripper(g))} states no kgad:fingerMaterial"),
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
    ctx: _Context, rule: Identifier, input_node: Identifier, arg: str, quantity: Identifier, depth: int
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
        return _fact(ctx, rule, quantity, arg)  # type: ignore[arg-type]
    on = _lookup_node(ctx, rule, found[0][0], arg)
    value = number(g, on, quantity, required=False)  # type: ignore[arg-type]
    if value is None:
        raise GraphError(
            f"{where(g)}: rule {curie(g, rule)} needs {curie(g, quantity)} (argument {arg!r}) on "
            f"{curie(g, on)}, which does not state it"
        )
    return value


def _evaluate(
    ctx: _Context, rule: Identifier, formula: str, given: Mapping[str, float], depth: int = 0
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
    return f"{_label(graph, subject)} ({curie(graph, subject)})"


def _bound(ctx: _Context, parameter: str, given: Mapping[str, float]) -> Bound:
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
    return _bound(_context(graph, name), parameter, others)


def design_bounds(graph: rdflib.Graph, name: str, design: Design) -> dict[str, Bound]:
    """:func:`feasible_bounds` of each design parameter given the other three of ``design``."""
    ctx = _context(graph, name)
    values = {p: float(getattr(design, p)) for p in PARAMETERS}
    return {p: _bound(ctx, p, {q: v for q, v in values.items() if q != p}) for p in PARAMETERS}


# --- recommendation --------------------------------------------------------------------------


def best_pad_friction(graph: rdflib.Graph, name: str) -> tuple[str, float] | None:
    """The pad material with the highest friction coefficient against the object's material."""
    obj = _object_node(graph, name)
    material = node(graph, obj, KGAD.hasMaterial, required=False)
    if material is None:
        return None
    best: tuple[str, float] | None = None
    for pair, pad in rows(graph, _FRICTION_PAIRS, {"material": material}):
        mu = number(graph, pair, KGAD.frictionCoefficient)
        assert mu is not None
        if best is None or mu > best[1]:
            best = (local_name(pad), mu)
    return best


# --- derived quantities: the Hertz contact model ----------------------------------------------

#: Rules deeper than this (a derived quantity needing a derived quantity ...) are a cycle.
_MAX_DEPTH = 8


def _derived_quantities(graph: rdflib.Graph) -> set[Identifier]:
    return {row[0] for row in rows(graph, _DERIVED_QUANTITIES)}


def _derive(ctx: _Context, quantity: Identifier, depth: int = 0) -> float | None:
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


def pad_materials(graph: rdflib.Graph) -> list[str]:
    """Local names of the graph's pad materials (kgad:PadMaterial), sorted."""
    return sorted(local_name(row[0]) for row in rows(graph, _PADS))


def _pad_node(graph: rdflib.Graph, pad: str) -> Identifier:
    wanted = pad.strip().lower()
    for (candidate,) in rows(graph, _PADS):
        labels = {str(row[0]).lower() for row in rows(graph, _LABELS, {"s": candidate})}
        if wanted == local_name(candidate).lower() or wanted in labels:
            return candidate  # type: ignore[no-any-return]
    raise ValueError(f"unknown pad material {pad!r}; allowed: {', '.join(pad_materials(graph))}")


def contact_model(graph: rdflib.Graph, name: str, pad: str | None = None) -> ContactModel | None:
    """The Hertz contact model (paper eq. 5) of pad material ``pad`` against object ``name``.

    Only objects for which a rule of kgad:DamagePressure applies (those with a damage limit) have
    one; others give None. ``pad`` is a pad material's local name or label; by default the best
    pad for the object's material (:func:`best_pad_friction`, as :func:`recommend` uses). The
    radius (kgad:ContactRadius), the pad-object modulus (kgad:PadContactModulus) and the damage
    pressure are each evaluated from their rule nodes in the graph.
    """
    ctx = _context(graph, name)
    damage = _derive(ctx, KGAD.DamagePressure)
    if damage is None:
        return None
    if pad is not None:
        ctx = dataclasses.replace(ctx, pad=_pad_node(graph, pad))  # else the context's best pad
    radius, e_star = (_derive(ctx, q) for q in (KGAD.ContactRadius, KGAD.PadContactModulus))
    for quantity, value in ((KGAD.ContactRadius, radius), (KGAD.PadContactModulus, e_star)):
        if value is None:
            raise GraphError(
                f"{where(graph)}: {curie(graph, ctx.obj)} has a damage pressure but no rule for "
                f"{curie(graph, quantity)} applies to it"
            )
    assert radius is not None and e_star is not None
    return ContactModel(radius=radius, e_star=e_star, damage_pressure=damage)


# --- reward weights --------------------------------------------------------------------------


def reward_weights(graph: rdflib.Graph, name: str) -> dict[str, float]:
    """Overrides of reward-function fields for task ``name``, from the graph's kgad:RewardProfile nodes.

    Profiles are linked by ``kgad:rewardProfile`` from the object, its material, the gripper, the
    finger material or the environment; each ``kgad:weight`` entry names a field (``kgad:field``)
    and either a typed ``kgad:value`` or a ``kgad:quantity`` looked up like a rule input. A field
    stated for the object overrides the same field stated for the gripper (the lookup order).

    The keys are meant to be field names of ``kgad.envs.reward.RewardConfig``; this module does
    not import the environment, so the caller validates them (e.g. against
    ``dataclasses.fields(RewardConfig)``).
    """
    ctx = _context(graph, name)
    g = ctx.graph
    out: dict[str, float] = {}
    for holder in reversed(ctx.chain):  # the object last, so that its profile wins
        own: dict[str, float] = {}
        for weight, field_name in rows(g, _REWARD_WEIGHTS, {"holder": holder}):
            key = str(field_name)
            if key in own:
                raise GraphError(
                    f"{where(g)}: the reward profiles of {curie(g, holder)} state field {key!r} twice"
                )
            value = number(g, weight, KGAD.value, required=False)
            quantity = node(g, weight, KGAD.quantity, required=False)
            if (value is None) == (quantity is None):
                raise GraphError(
                    f"{where(g)}: reward weight {curie(g, weight)} (field {key!r}) of {curie(g, holder)} "
                    "must state exactly one of kgad:value and kgad:quantity"
                )
            if quantity is not None:
                value = _fact(ctx, weight, quantity, key)  # type: ignore[arg-type]
            assert value is not None
            own[key] = float(value)
        out.update(own)
    return out


# --- grasp strategy --------------------------------------------------------------------------


def grasp_strategy(graph: rdflib.Graph, name: str) -> GraspStrategy:
    """How to grasp task ``name``'s object: the ``kgad:GraspStrategy`` linked by
    ``kgad:graspStrategy`` from the object, else its material, else the gripper (the first that
    links one), its phases in ``kgad:phaseOrder`` and every phase's settings. Raises a GraphError
    naming what is wrong: no strategy, two on one holder, a phase sequence or setting name that
    :class:`~kgad.design.GraspStrategy` does not allow, a setting stated twice or missing."""
    ctx = _context(graph, name)
    g = ctx.graph
    for holder in ctx.chain:
        found = [row[0] for row in rows(g, _STRATEGIES, {"holder": holder})]
        if len(found) > 1:
            raise GraphError(f"{where(g)}: {curie(g, holder)} links {len(found)} grasp strategies; at most one is allowed")
        if found:
            return _strategy(g, found[0])
    raise GraphError(
        f"{where(g)}: no kgad:graspStrategy for {curie(g, ctx.obj)}: link one from the object, its material "
        "or the gripper"
    )


def _strategy(g: rdflib.Graph, strategy: Identifier) -> GraspStrategy:
    allowed = GraspStrategy.settings()
    phases: list[str] = []
    settings: dict[str, float] = {}
    for phase, phase_name, _ in rows(g, _STRATEGY_PHASES, {"strategy": strategy}):
        phases.append(str(phase_name))
        for setting, setting_name in rows(g, _PHASE_SETTINGS, {"phase": phase}):
            key = str(setting_name)
            if key not in allowed:
                raise GraphError(
                    f"{where(g)}: grasp strategy {curie(g, strategy)}, phase {phase_name}: setting {key!r} is not "
                    f"a strategy setting; allowed: {', '.join(allowed)}"
                )
            if key in settings:
                raise GraphError(f"{where(g)}: grasp strategy {curie(g, strategy)} states setting {key!r} twice")
            settings[key] = number(g, setting, KGAD.settingValue)  # type: ignore[assignment]
    missing = [k for k in allowed if k not in settings]
    if missing:
        raise GraphError(f"{where(g)}: grasp strategy {curie(g, strategy)} lacks the settings {', '.join(missing)}")
    types = {f.name: f.type for f in dataclasses.fields(GraspStrategy)}
    typed = {k: int(v) if types[k] in ("int", int) and float(v).is_integer() else float(v) for k, v in settings.items()}
    try:
        return GraspStrategy(phases=tuple(phases), **typed)  # type: ignore[arg-type]
    except ValueError as err:
        raise GraphError(f"{where(g)}: {curie(g, strategy)}: {err}") from None


def thresholds(graph: rdflib.Graph, name: str) -> dict[str, float]:
    """The task's safety thresholds from the graph: the object's damage force [N] and, where a
    contact model applies, its damage pressure [Pa] and the Hertz contact's radius and modulus
    with the recommended pad (empty for an object without a damage limit)."""
    obj = _object_node(graph, name)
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


def _required(graph: rdflib.Graph, subject: Identifier, prop: URIRef) -> float:
    value = number(graph, subject, prop)
    assert value is not None
    return value


def _target(ctx: _Context, parameter: str, bound: Bound, preferred: float | None) -> float:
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
    from kgad.kg.experience import recorded  # experience builds on this module

    ctx = _context(graph, name)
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
            bound = _bound(ctx, p, {q: v for q, v in values.items() if q != p})
            values[p] = _target(ctx, p, bound, preferred.get(p))
        if all(math.isclose(values[p], previous[p], rel_tol=1e-12) for p in PARAMETERS):
            break
    constants = gripper_constants(graph)
    if "finger_density" not in constants:
        gripper = _gripper(graph)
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
