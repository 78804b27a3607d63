"""Entity lookups in the graph: objects, the gripper, design parameters, labels, pad materials.

The objects (task names), the one gripper and its constants, the design parameters' nodes,
labels, the pad materials and the best pad for an object's material.

:func:`object_node` and :func:`gripper_node` find the nodes the rules and the design experience
start from.
"""

from __future__ import annotations

import rdflib
from rdflib.term import Identifier, URIRef

from kgad import mechanics
from kgad.design import PARAMETERS
from kgad.facts import GripperFacts
from kgad.kg.graph import KGAD, GraphError, curie, local_name, node, number, prepare, rows, where

_OBJECTS = prepare("""SELECT DISTINCT ?obj WHERE { ?obj rdf:type/rdfs:subClassOf* kgad:GraspObject . }""")
_LABELS = prepare("""SELECT ?label WHERE { ?s rdfs:label ?label . }""")
_GRIPPERS = prepare(
    """SELECT DISTINCT ?g WHERE { ?g rdf:type/rdfs:subClassOf* kgad:TwoFingerTranslationalGripper . }"""
)
_PARAMETERS = prepare(
    """SELECT ?param ?name WHERE { ?param a kgad:DesignParameter ; kgad:parameterName ?name . }"""
)
_PADS = prepare("""SELECT DISTINCT ?pad WHERE { ?pad rdf:type/rdfs:subClassOf* kgad:PadMaterial . }""")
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


def _objects(graph: rdflib.Graph) -> list[URIRef]:
    return sorted(row[0] for row in rows(graph, _OBJECTS) if isinstance(row[0], URIRef))


def task_names(graph: rdflib.Graph) -> list[str]:
    """Lowercase names of the objects the graph describes, sorted (e.g. ``["cube", "egg", "gear"]``)."""
    return sorted({local_name(obj).lower() for obj in _objects(graph)})


def object_node(graph: rdflib.Graph, name: str) -> URIRef:
    """The object node named ``name`` (case-insensitive local name or label); ValueError if none."""
    wanted = name.strip().lower()
    for obj in _objects(graph):
        labels = {str(row[0]).lower() for row in rows(graph, _LABELS, {"s": obj})}
        if wanted == local_name(obj).lower() or wanted in labels:
            return obj
    raise ValueError(f"unknown task/object {name!r}; allowed: {', '.join(task_names(graph))}")


def gripper_node(graph: rdflib.Graph) -> Identifier:
    """The graph's one kgad:TwoFingerTranslationalGripper; a GraphError unless exactly one."""
    found = [row[0] for row in rows(graph, _GRIPPERS)]
    if len(found) != 1:
        raise GraphError(
            f"{where(graph)}: expected exactly one kgad:TwoFingerTranslationalGripper, found {len(found)}"
        )
    return found[0]


def parameter_nodes(graph: rdflib.Graph) -> dict[str, Identifier]:
    """The kgad:DesignParameter node of each design parameter, by name (all must be stated)."""
    found = {str(row[1]): row[0] for row in rows(graph, _PARAMETERS)}
    missing = [p for p in PARAMETERS if p not in found]
    if missing:
        raise GraphError(
            f"{where(graph)}: no kgad:DesignParameter with kgad:parameterName {', '.join(missing)}"
        )
    return found


def label(graph: rdflib.Graph, subject: Identifier) -> str:
    """``subject``'s rdfs:label (the least, if several), else its local name."""
    labels = [str(row[0]) for row in rows(graph, _LABELS, {"s": subject})]
    return min(labels) if labels else local_name(subject)


def gripper_constants(graph: rdflib.Graph) -> dict[str, float]:
    """The gripper's fixed facts: finger_width, finger_thickness [m] (required) and the others stated."""
    gripper = gripper_node(graph)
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
    gripper = gripper_node(graph)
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
        modulus = number(graph, pad_node(graph, best[0]), KGAD.elasticModulus, required=False)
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


# --- pad materials ---------------------------------------------------------------------------


def best_pad_friction(graph: rdflib.Graph, name: str) -> tuple[str, float] | None:
    """The pad material with the highest friction coefficient against the object's material."""
    obj = object_node(graph, name)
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


def pad_materials(graph: rdflib.Graph) -> list[str]:
    """Local names of the graph's pad materials (kgad:PadMaterial), sorted."""
    return sorted(local_name(row[0]) for row in rows(graph, _PADS))


def pad_node(graph: rdflib.Graph, pad: str) -> Identifier:
    """The pad material node named ``pad`` (case-insensitive local name or label); ValueError if none."""
    wanted = pad.strip().lower()
    for (candidate,) in rows(graph, _PADS):
        labels = {str(row[0]).lower() for row in rows(graph, _LABELS, {"s": candidate})}
        if wanted == local_name(candidate).lower() or wanted in labels:
            return candidate  # type: ignore[no-any-return]
    raise ValueError(f"unknown pad material {pad!r}; allowed: {', '.join(pad_materials(graph))}")
