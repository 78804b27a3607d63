"""Tests of the three-layer domain ontology (kgad/kg/data/taxonomy.ttl) in the shipped graph.

Every query is a constant SPARQL string; values are passed only through ``initBindings``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import rdflib
from rdflib import RDF, RDFS, Literal, URIRef

import kgad
import kgad.mechanics
from kgad.design import PARAMETERS
from kgad.kg import KGAD, load_graph

TAXONOMY = URIRef("https://kgad.dev/ontology/taxonomy")
PREFIXES = {
    "kgad": KGAD,
    "rdf": RDF,
    "rdfs": RDFS,
    "owl": rdflib.OWL,
    "dcterms": rdflib.DCTERMS,
    "xsd": rdflib.XSD,
    "qudt": rdflib.Namespace("http://qudt.org/schema/qudt/"),
}


@pytest.fixture(scope="module")
def g() -> rdflib.Graph:
    return load_graph()


def select(graph: rdflib.Graph, query: str, **bindings) -> list[tuple]:
    return [tuple(row) for row in graph.query(query, initNs=PREFIXES, initBindings=bindings)]  # type: ignore[arg-type]


def ask(graph: rdflib.Graph, query: str, **bindings) -> bool:
    return bool(graph.query(query, initNs=PREFIXES, initBindings=bindings).askAnswer)


def column(graph: rdflib.Graph, query: str, **bindings) -> set:
    return {row[0] for row in select(graph, query, **bindings)}


# --- category layer ------------------------------------------------------------------------------

FACETS = {
    KGAD.EndEffectorByFunction: {
        KGAD.GraspingEndEffector,
        KGAD.ManipulatingEndEffector,
        KGAD.SensingEndEffector,
        KGAD.MultiFunctionalEndEffector,
    },
    KGAD.EndEffectorByDrive: {KGAD.ElectricEndEffector, KGAD.PneumaticEndEffector, KGAD.HydraulicEndEffector},
    KGAD.EndEffectorByStructure: {
        KGAD.RigidEndEffector,
        KGAD.FlexibleEndEffector,
        KGAD.FlexibleVersatileEndEffector,
    },
    KGAD.EndEffectorByApplication: {
        KGAD.IndustrialEndEffector,
        KGAD.MedicalEndEffector,
        KGAD.ServiceEndEffector,
        KGAD.AgriculturalEndEffector,
    },
    KGAD.EndEffectorByFlexibility: {KGAD.FixedEndEffector, KGAD.VariableEndEffector},
}

_FACETS = "SELECT ?facet WHERE { ?facet a kgad:ClassificationFacet }"
_SUBCLASSES = """SELECT DISTINCT ?c WHERE {
    ?c rdfs:subClassOf+ ?facet . ?facet rdfs:subClassOf+ kgad:EndEffector . FILTER isIRI(?c) }"""
_DIRECT_SUBCLASSES = "SELECT ?c WHERE { ?c rdfs:subClassOf ?facet . FILTER isIRI(?c) }"


def test_five_facets_each_with_at_least_two_categories_below_end_effector(g):
    assert column(g, _FACETS) == set(FACETS)
    for facet in FACETS:
        assert len(column(g, _SUBCLASSES, facet=facet)) >= 2, facet


@pytest.mark.parametrize("facet", sorted(FACETS))
def test_facet_holds_the_paper_categories(g, facet):
    assert column(g, _DIRECT_SUBCLASSES, facet=facet) >= FACETS[facet]


_SUBCLASS_OF = "ASK { ?c rdfs:subClassOf+ ?d }"


def test_translational_gripper_is_a_grasping_end_effector(g):
    for ancestor in (KGAD.EndEffector, KGAD.GraspingEndEffector, KGAD.TwoFingerGripper):
        assert ask(g, _SUBCLASS_OF, c=KGAD.TwoFingerTranslationalGripper, d=ancestor), ancestor
    for category in (KGAD.RigidEndEffector, KGAD.FixedEndEffector):
        assert ask(g, _SUBCLASS_OF, c=KGAD.TwoFingerTranslationalGripper, d=category), category
    # not every translational gripper is electric (pneumatic ones are a large catalogue class)
    assert not ask(g, _SUBCLASS_OF, c=KGAD.TwoFingerTranslationalGripper, d=KGAD.ElectricEndEffector)


_INSTANCE_CATEGORY_IN_FACET = """SELECT DISTINCT ?cat WHERE {
    ?x rdf:type/rdfs:subClassOf* ?cat . ?cat rdfs:subClassOf ?facet . FILTER isIRI(?cat) }"""


def test_the_gripper_instance_is_classified_in_every_facet(g):
    expected = {
        KGAD.EndEffectorByFunction: {KGAD.GraspingEndEffector},
        KGAD.EndEffectorByDrive: {KGAD.ElectricEndEffector},
        KGAD.EndEffectorByStructure: {KGAD.RigidEndEffector},
        KGAD.EndEffectorByApplication: {KGAD.IndustrialEndEffector},
        KGAD.EndEffectorByFlexibility: {KGAD.FixedEndEffector},
    }
    for facet, categories in expected.items():
        assert column(g, _INSTANCE_CATEGORY_IN_FACET, x=KGAD.KgadGripper, facet=facet) == categories, facet


_DISJOINT_VIOLATIONS = """SELECT ?x ?a ?b WHERE {
    ?a owl:disjointWith ?b .
    ?x (rdf:type|rdfs:subClassOf)/rdfs:subClassOf* ?a .
    ?x (rdf:type|rdfs:subClassOf)/rdfs:subClassOf* ?b . }"""


def test_disjoint_categories_share_no_member(g):
    assert select(g, "SELECT ?a WHERE { ?a owl:disjointWith ?b }")
    assert select(g, _DISJOINT_VIOLATIONS) == []


_DRIVE_OPTIONS = (
    "SELECT ?d WHERE { kgad:TwoFingerTranslationalGripper kgad:hasDriveOption ?d . ?d a kgad:DriveMechanism }"
)
_GRIPPER_DRIVES = """SELECT ?d WHERE {
    ?gripper rdf:type/rdfs:subClassOf* kgad:TwoFingerTranslationalGripper ; kgad:hasDrive ?d }"""


def test_translational_gripper_has_exactly_the_three_drives(g):
    options = column(g, _DRIVE_OPTIONS)
    assert options == {KGAD.LinkageGuideDrive, KGAD.GearRackDrive, KGAD.BidirectionalScrewDrive}
    drives = column(g, _GRIPPER_DRIVES)
    assert drives and drives <= options


_PARTS = "SELECT ?part WHERE { kgad:KgadGripper kgad:hasPart+ ?part }"
_PARTS_VIA_SUBPROPERTY = """SELECT ?part WHERE {
    kgad:KgadGripper ?p ?part . ?p rdfs:subPropertyOf* kgad:hasPart }"""


def test_gripper_has_palm_fingers_pads_and_drive(g):
    parts = column(g, _PARTS)
    kinds = {kind for part in parts for kind in g.objects(part, RDF.type)}
    assert {KGAD.Palm, KGAD.Finger, KGAD.FingerPad} <= kinds
    assert len([p for p in parts if (p, RDF.type, KGAD.Finger) in g]) == 2
    assert KGAD.BidirectionalScrewDrive in column(g, _PARTS_VIA_SUBPROPERTY)


# --- capability and parameter layer ------------------------------------------------------------

_PARAMETER_FACTS = """SELECT ?p ?unit ?lo ?hi (isNumeric(?lo) AS ?nlo) (isNumeric(?hi) AS ?nhi) WHERE {
    ?p a kgad:DesignParameter .
    OPTIONAL { ?p qudt:hasUnit/qudt:symbol ?unit } OPTIONAL { ?p kgad:typicalMin ?lo } OPTIONAL { ?p kgad:typicalMax ?hi } }"""


def test_every_design_parameter_has_a_unit_and_a_numeric_range(g):
    found = select(g, _PARAMETER_FACTS)
    assert len({row[0] for row in found}) >= 15
    for param, unit, lo, hi, numeric_lo, numeric_hi in found:
        assert isinstance(unit, Literal) and str(unit), param
        assert numeric_lo is not None and numeric_lo.toPython(), param
        assert numeric_hi is not None and numeric_hi.toPython(), param
        assert lo.toPython() < hi.toPython(), param
        assert lo.toPython() >= 0.0, param
        assert list(g.objects(param, rdflib.DCTERMS.source)), param
        assert list(g.objects(param, RDFS.label)), param


_SWEPT = "SELECT ?name WHERE { ?p a kgad:DesignParameter ; kgad:parameterName ?name }"


def test_only_the_four_design_variables_are_swept(g):
    assert sorted(str(n) for n in column(g, _SWEPT)) == sorted(PARAMETERS)


_GROUPS = "SELECT ?group WHERE { ?group a kgad:ParameterGroup }"
_MEMBERS = "SELECT ?p WHERE { ?p kgad:inParameterGroup ?group }"
_GROUPS_OF = "SELECT ?group WHERE { ?p kgad:inParameterGroup ?group . ?group a kgad:ParameterGroup }"
_ALL_PARAMETERS = "SELECT ?p WHERE { ?p a kgad:DesignParameter }"


def test_parameter_groups(g):
    groups = column(g, _GROUPS)
    assert groups == {
        KGAD.GeometricParameters,
        KGAD.MechanicalParameters,
        KGAD.ExecutionParameters,
        KGAD.EnergyParameters,
        KGAD.SafetyReliabilityParameters,
    }
    for group in groups:
        assert len(column(g, _MEMBERS, group=group)) >= 2, group
    for param in column(g, _ALL_PARAMETERS):
        assert len(column(g, _GROUPS_OF, p=param)) == 1, param
    expected = {
        KGAD.Length: KGAD.GeometricParameters,
        KGAD.Stroke: KGAD.GeometricParameters,
        KGAD.Force: KGAD.MechanicalParameters,
        KGAD.Friction: KGAD.MechanicalParameters,
    }
    for param, group in expected.items():
        assert column(g, _GROUPS_OF, p=param) == {group}, param


_VALUE_PROPERTIES = """SELECT ?param ?prop ?lo ?hi WHERE {
    ?param a kgad:DesignParameter ; kgad:valueProperty ?prop ; kgad:typicalMin ?lo ; kgad:typicalMax ?hi }"""
_GRIPPER_VALUE = """SELECT ?v WHERE {
    ?gripper rdf:type/rdfs:subClassOf* kgad:TwoFingerTranslationalGripper ; ?prop ?v }"""


def test_gripper_values_lie_in_their_parameters_typical_ranges(g):
    found = select(g, _VALUE_PROPERTIES)
    assert len(found) >= 3
    for param, prop, lo, hi in found:
        values = column(g, _GRIPPER_VALUE, prop=prop)
        assert values, f"no gripper states {prop} ({param})"
        for v in values:
            assert isinstance(v, Literal) and isinstance(v.toPython(), float), (param, v)
            assert lo.toPython() <= v.toPython() <= hi.toPython(), (param, v)


_HAS_PARAMETER_PATH = "SELECT ?p WHERE { kgad:KgadGripper (kgad:hasParameter|kgad:hasDesignParameter) ?p }"
_HAS_PARAMETER_SUB = (
    "SELECT ?p WHERE { kgad:KgadGripper ?prop ?p . ?prop rdfs:subPropertyOf* kgad:hasParameter }"
)
_SWEPT_NODES = "SELECT ?p WHERE { ?p kgad:parameterName ?name }"


def test_design_parameters_are_visible_through_has_parameter(g):
    assert (KGAD.hasDesignParameter, RDFS.subPropertyOf, KGAD.hasParameter) in g
    swept = column(g, _SWEPT_NODES)
    assert len(swept) == 4
    via_path = column(g, _HAS_PARAMETER_PATH)
    via_sub = column(g, _HAS_PARAMETER_SUB)
    assert swept <= via_path
    assert via_path == via_sub
    assert via_path - swept  # the gripper also has non-swept parameters (finger section, ...)


_MADE_OF = "SELECT ?s ?m WHERE { ?s ?prop ?m . ?prop rdfs:subPropertyOf* kgad:madeOf }"


def test_material_links_are_made_of(g):
    for prop in (KGAD.hasMaterial, KGAD.fingerMaterial):
        assert (prop, RDFS.subPropertyOf, KGAD.madeOf) in g
    made_of = dict(select(g, _MADE_OF))
    for obj in (KGAD.Egg, KGAD.Cube, KGAD.Gear, KGAD.KgadGripper, KGAD.KgadLeftFinger):
        assert obj in made_of, obj
    assert ask(g, "ASK { ?s kgad:madeOf ?m }")


_CONSTRAINED = "SELECT ?p ?rule WHERE { ?p kgad:constrainedBy ?rule }"
_IS_BOUND_RULE = "ASK { ?rule a kgad:Rule ; kgad:output ?p ; kgad:side ?side }"
_BOUND_RULES = "SELECT ?p ?rule WHERE { ?rule a kgad:Rule ; kgad:output ?p ; kgad:side ?side }"


def test_constrained_by_targets_are_rules_bounding_that_parameter(g):
    pairs = set(select(g, _CONSTRAINED))
    assert pairs
    for param, rule in pairs:
        assert ask(g, _IS_BOUND_RULE, rule=rule, p=param), (param, rule)
    missing = set(select(g, _BOUND_RULES)) - pairs
    assert not missing, (
        "taxonomy.ttl lacks kgad:constrainedBy for these (parameter, rule) pairs of kgad.ttl: "
        f"{sorted(missing)}"
    )
    expected = {
        KGAD.Force: {KGAD.ForceLaw, KGAD.FingerBendingStressForce, KGAD.DamageLimit},
        KGAD.Friction: {KGAD.ForceLawFriction},
        KGAD.Stroke: {KGAD.StrokeClearance},
        KGAD.Length: {KGAD.FingerReach, KGAD.FingerBendingStress},
    }
    for param, rules in expected.items():
        assert rules <= {r for p, r in pairs if p == param}, param


_FUNCTIONS = "SELECT ?f WHERE { ?f a kgad:Function }"
_CONTROL_METHODS = "SELECT ?m WHERE { ?m a kgad:ControlMethod }"
_CAPABILITIES = "SELECT ?c WHERE { ?c rdf:type/rdfs:subClassOf* kgad:TaskCapability }"
_CAPABILITY_KINDS = "SELECT ?k WHERE { ?k rdfs:subClassOf kgad:TaskCapability . ?c a ?k }"


def test_middle_layer_concepts(g):
    assert {
        KGAD.GraspFunction,
        KGAD.HoldFunction,
        KGAD.LiftFunction,
        KGAD.TransportFunction,
        KGAD.PlaceFunction,
        KGAD.ReleaseFunction,
    } <= column(g, _FUNCTIONS)
    assert column(g, _CONTROL_METHODS) >= {
        KGAD.PositionControl,
        KGAD.SpeedControl,
        KGAD.ForceControl,
        KGAD.ImpedanceControl,
        KGAD.LearningBasedControl,
    }
    assert column(g, _CAPABILITY_KINDS) == {
        KGAD.ObjectAdaptability,
        KGAD.GraspPerformanceIndicator,
        KGAD.FineManipulationCapability,
        KGAD.SafetyIndicator,
    }
    assert len(column(g, _CAPABILITIES)) >= 6


_OBJECTS = "SELECT ?o WHERE { ?o rdf:type/rdfs:subClassOf* kgad:GraspObject }"
_TASKS_OF = "SELECT ?t WHERE { ?t a kgad:Task ; kgad:taskObject ?o }"
_TASK_FUNCTIONS = "SELECT ?f WHERE { ?t kgad:requiresFunction ?f }"
_TASK_CAPABILITIES = "SELECT ?c WHERE { ?t kgad:requiresCapability ?c }"
_SUITABLE = "SELECT ?x WHERE { ?x kgad:suitableFor ?t }"


def test_a_grasp_lift_move_place_task_per_object(g):
    # the paper's three objects; an object added later needs only its facts (README), no task node
    objects = {KGAD.Egg, KGAD.Cube, KGAD.Gear}
    assert column(g, _OBJECTS) >= objects
    for obj in objects:
        tasks = column(g, _TASKS_OF, o=obj)
        assert len(tasks) == 1, obj
        (task,) = tasks
        assert {
            KGAD.GraspFunction,
            KGAD.LiftFunction,
            KGAD.TransportFunction,
            KGAD.PlaceFunction,
        } <= column(g, _TASK_FUNCTIONS, t=task)
        assert column(g, _TASK_CAPABILITIES, t=task), task
        suitable = column(g, _SUITABLE, t=task)
        assert KGAD.KgadGripper in suitable, task
        assert suitable & column(g, "SELECT ?d WHERE { ?d a kgad:DriveMechanism }"), task
    egg_task = column(g, _TASKS_OF, o=KGAD.Egg).pop()
    assert KGAD.DamageFreeHandling in column(g, _TASK_CAPABILITIES, t=egg_task)


# --- implementation layer ------------------------------------------------------------------------

_IMPLEMENTED = "SELECT ?x WHERE { ?m kgad:implementedBy ?x }"
_FORMULA = "SELECT ?f WHERE { ?rule kgad:formula ?f }"


def test_mechanics_models_are_realised_by_the_rules(g):
    expected = {
        KGAD.HertzSpherePlaneContact: {KGAD.DamagePressureRule},
        KGAD.CoulombFrictionGraspLaw: {KGAD.ForceLaw, KGAD.ForceLawFriction},
        KGAD.EulerBernoulliCantileverFinger: {KGAD.FingerBendingStress, KGAD.FingerBendingStressForce},
        KGAD.ObjectDamageThreshold: {KGAD.DamageLimit},
        KGAD.GraspGeometryFeasibility: {KGAD.StrokeClearance, KGAD.FingerReach},
    }
    assert (KGAD.HertzSpherePlaneContact, RDF.type, KGAD.ContactModel) in g
    for model, rules in expected.items():
        assert rules <= column(g, _IMPLEMENTED, m=model), model
        for rule in column(g, _IMPLEMENTED, m=model):
            assert (rule, RDF.type, KGAD.Rule) in g, rule
            (formula,) = column(g, _FORMULA, rule=rule)
            assert callable(getattr(kgad.mechanics, str(formula), None)), formula


_ALGORITHMS_OF = (
    "SELECT ?a WHERE { ?m kgad:implementedBy ?a . ?a rdf:type/rdfs:subClassOf* kgad:ControlAlgorithm }"
)
_ALGORITHM_KINDS = "SELECT ?k WHERE { ?k rdfs:subClassOf kgad:ControlAlgorithm }"
_INSTANCES = "SELECT ?x WHERE { ?x a ?k }"


def test_control_methods_are_refined_by_algorithms(g):
    for method in column(g, _CONTROL_METHODS):
        assert column(g, _ALGORITHMS_OF, m=method), method
    assert {KGAD.PPO, KGAD.SAC, KGAD.TD3, KGAD.DDPG} <= column(g, _ALGORITHMS_OF, m=KGAD.LearningBasedControl)
    assert KGAD.PIDControl in column(g, _ALGORITHMS_OF, m=KGAD.PositionControl)
    assert KGAD.ModelPredictiveControl in column(g, _ALGORITHMS_OF, m=KGAD.PositionControl)
    kinds = column(g, _ALGORITHM_KINDS)
    assert len(kinds) == 5
    for kind in kinds:
        assert column(g, _INSTANCES, k=kind), kind


_STRATEGY = """SELECT ?s WHERE {
    ?s a kgad:LearningOptimisationStrategy ; kgad:implementedBy kgad:PPO ; kgad:guidedBy ?rule }"""
_OPTIMISED = "SELECT ?p WHERE { ?s kgad:optimises ?p }"
_GUIDES = "SELECT ?rule WHERE { ?s kgad:guidedBy ?rule }"
_BOUNDED = "SELECT ?p WHERE { ?rule a kgad:Rule ; kgad:output ?p ; kgad:side ?side }"
_SENSOR_DATA = "SELECT ?d WHERE { ?d a kgad:SensorData }"


def test_learning_strategy_and_sensor_data(g):
    strategies = column(g, _STRATEGY)
    assert KGAD.KnowledgeGuidedPPO in strategies
    for strategy in strategies:  # the prior comes from rules that bound a parameter it optimises
        optimised = column(g, _OPTIMISED, s=strategy)
        for rule in column(g, _GUIDES, s=strategy):
            assert column(g, _BOUNDED, rule=rule) & optimised, (strategy, rule)
    assert column(g, _OPTIMISED, s=KGAD.KnowledgeGuidedPPO) == column(g, _SWEPT_NODES)
    assert column(g, _SENSOR_DATA) >= {
        KGAD.FingerContactState,
        KGAD.JointEncoderReading,
        KGAD.ForceTorqueReading,
        KGAD.ObjectPoseEstimate,
    }


_CODE = "SELECT ?x ?module WHERE { ?x kgad:implementedInCode ?module }"


def test_code_references_name_existing_modules(g):
    found = select(g, _CODE)
    assert found
    root = Path(kgad.__file__).resolve().parent.parent
    for node, module in found:
        path = root.joinpath(*str(module).split("."))
        assert path.with_suffix(".py").is_file() or (path / "__init__.py").is_file(), (node, module)


# --- relations -----------------------------------------------------------------------------------

FIGURE_4 = [
    KGAD.hasPart,
    KGAD.hasParameter,
    KGAD.hasFunction,
    KGAD.implementedBy,
    KGAD.constrainedBy,
    KGAD.suitableFor,
    KGAD.madeOf,
]
_USED = "ASK { ?s ?p ?o . ?p rdfs:subPropertyOf* ?rel }"
_DIRECTLY_USED = "ASK { ?s ?rel ?o }"
_DEFINED_PROPERTIES = """SELECT ?p WHERE {
    ?p rdfs:isDefinedBy ?module . { ?p a owl:ObjectProperty } UNION { ?p a owl:AnnotationProperty } }"""


@pytest.mark.parametrize("relation", FIGURE_4, ids=lambda r: r.split("#")[-1])
def test_figure_4_relation_is_declared_and_used(g, relation):
    assert (relation, RDF.type, rdflib.OWL.ObjectProperty) in g
    assert list(g.objects(relation, RDFS.label)), relation
    assert ask(g, _DIRECTLY_USED, rel=relation), relation


def test_is_a_relation_is_used(g):
    assert ask(g, "ASK { ?c rdfs:subClassOf kgad:EndEffector . ?x rdf:type/rdfs:subClassOf+ ?c }")


def test_every_relation_of_the_module_is_used(g):
    relations = column(g, _DEFINED_PROPERTIES, module=TAXONOMY)
    assert set(FIGURE_4) <= relations
    for relation in relations:
        assert ask(g, _USED, rel=relation), relation


_CONSTRAINED_RELATIONS = """SELECT DISTINCT ?p WHERE {
    ?p rdfs:isDefinedBy ?module ; a owl:ObjectProperty . { ?p rdfs:domain ?c } UNION { ?p rdfs:range ?c } }"""
_DOMAIN_VIOLATIONS = """SELECT ?s WHERE {
    ?s ?p ?o .
    FILTER NOT EXISTS { ?s rdf:type/rdfs:subClassOf* ?class . ?p rdfs:domain/(owl:unionOf/rdf:rest*/rdf:first)? ?class }
}"""
_RANGE_VIOLATIONS = """SELECT ?o WHERE {
    ?s ?p ?o .
    FILTER NOT EXISTS { ?o rdf:type/rdfs:subClassOf* ?class . ?p rdfs:range/(owl:unionOf/rdf:rest*/rdf:first)? ?class }
}"""


def test_relations_respect_their_domain_and_range(g):
    constrained = column(g, _CONSTRAINED_RELATIONS, module=TAXONOMY)
    assert len(constrained) >= 10
    for prop in constrained:
        if list(g.objects(prop, RDFS.domain)):
            assert select(g, _DOMAIN_VIOLATIONS, p=prop) == [], prop
        if list(g.objects(prop, RDFS.range)):
            assert select(g, _RANGE_VIOLATIONS, p=prop) == [], prop


# --- layers ----------------------------------------------------------------------------------------

_LAYERS = "SELECT ?layer ?order WHERE { ?layer a kgad:ModelLayer ; kgad:layerOrder ?order }"
_LAYER_OF = "SELECT DISTINCT ?layer WHERE { ?x rdf:type?/rdfs:subClassOf*/kgad:layer ?layer }"
_LAYERED_NODES = """SELECT DISTINCT ?x ?layer WHERE {
    ?x rdf:type?/rdfs:subClassOf*/kgad:layer ?layer . FILTER isIRI(?x) }"""
_MODULE_CLASSES = """SELECT ?c WHERE {
    ?c a owl:Class ; rdfs:isDefinedBy ?module .
    FILTER (?c NOT IN (kgad:ModelLayer, kgad:ClassificationFacet)) }"""

LAYER_OF_CLASS = {
    KGAD.EndEffector: KGAD.CategoryLayer,
    KGAD.TwoFingerTranslationalGripper: KGAD.CategoryLayer,
    KGAD.DriveMechanism: KGAD.CategoryLayer,
    KGAD.KgadGripper: KGAD.CategoryLayer,
    KGAD.Function: KGAD.CapabilityParameterLayer,
    KGAD.DesignParameter: KGAD.CapabilityParameterLayer,
    KGAD.ParameterGroup: KGAD.CapabilityParameterLayer,
    KGAD.ControlMethod: KGAD.CapabilityParameterLayer,
    KGAD.TaskCapability: KGAD.CapabilityParameterLayer,
    KGAD.Task: KGAD.CapabilityParameterLayer,
    KGAD.ControlAlgorithm: KGAD.ImplementationLayer,
    KGAD.MechanicsModel: KGAD.ImplementationLayer,
    KGAD.SensorData: KGAD.ImplementationLayer,
    KGAD.LearningOptimisationStrategy: KGAD.ImplementationLayer,
    KGAD.Rule: KGAD.ImplementationLayer,
}


def test_three_layers_each_hold_nodes(g):
    layers = dict(select(g, _LAYERS))
    assert {layer: order.toPython() for layer, order in layers.items()} == {
        KGAD.CategoryLayer: 1,
        KGAD.CapabilityParameterLayer: 2,
        KGAD.ImplementationLayer: 3,
    }
    by_layer: dict = {}
    for node, layer in select(g, _LAYERED_NODES):
        by_layer.setdefault(layer, set()).add(node)
    for layer in layers:
        assert len(by_layer.get(layer, ())) >= 10, layer


def test_every_node_has_one_layer(g):
    for node, layer in LAYER_OF_CLASS.items():
        assert column(g, _LAYER_OF, x=node) == {layer}, node
    for cls in column(g, _MODULE_CLASSES, module=TAXONOMY):
        assert len(column(g, _LAYER_OF, x=cls)) == 1, cls
    counts: dict = {}
    for node, _ in select(g, _LAYERED_NODES):
        counts[node] = counts.get(node, 0) + 1
    assert {node for node, n in counts.items() if n > 1} == set()


_IMPLEMENTATIONS = "SELECT ?s ?o WHERE { ?s kgad:implementedBy ?o }"
_RELATION_FACTS = "SELECT ?s ?o WHERE { ?s ?p ?o . ?p a owl:ObjectProperty }"


def _layers_of(g: rdflib.Graph) -> dict:
    """Each layered IRI node -> the kgad:layerOrder of its layer."""
    order = {layer: o.toPython() for layer, o in select(g, _LAYERS)}
    return {node: order[layer] for node, layer in select(g, _LAYERED_NODES) if layer in order}


def test_relations_cross_the_layers(g):
    layer = _layers_of(g)
    implementations = select(g, _IMPLEMENTATIONS)
    assert implementations
    for s, o in implementations:
        assert s in layer and o in layer, (s, o)
        assert layer[o] == 3, (s, o)  # an implementation is an implementation-layer node
        assert layer[o] >= layer[s], (s, o)  # and never lies above what it implements
    crossings = {(layer[s], layer[o]) for s, o in select(g, _RELATION_FACTS) if s in layer and o in layer}
    assert {(1, 2), (2, 3), (1, 3)} <= crossings


_NUMERIC_SUBJECTS = """SELECT DISTINCT ?s WHERE {
    ?s ?p ?v . FILTER (isNumeric(?v) && isIRI(?s))
    { ?s a kgad:DesignParameter } UNION { ?s a/rdfs:isDefinedBy ?module } }"""
_NUMERIC_PROPERTY_VALUES = """SELECT ?s ?v WHERE {
    ?prop a owl:DatatypeProperty ; rdfs:range ?type . ?s ?prop ?v .
    FILTER (?type IN (xsd:double, xsd:integer) && datatype(?v) != ?type) }"""


def test_numbers_are_typed_and_sourced(g):
    subjects = column(g, _NUMERIC_SUBJECTS, module=TAXONOMY)
    assert len(subjects) >= 15
    for node in subjects:
        assert list(g.objects(node, rdflib.DCTERMS.source)), node
    for prop in (KGAD.typicalMin, KGAD.typicalMax, KGAD.layerOrder):
        assert select(g, _NUMERIC_PROPERTY_VALUES, prop=prop) == [], prop
    assert select(g, _NUMERIC_PROPERTY_VALUES) == []


_SWEPT_UNITS = """SELECT ?name ?symbol WHERE { ?p a kgad:DesignParameter ; kgad:parameterName ?name ;
    qudt:hasUnit ?u . ?u a qudt:Unit ; qudt:symbol ?symbol }"""


def test_units_are_qudt_units_and_the_swept_parameters_units_are_the_codes(g):
    from kgad.design import UNITS

    assert {str(n): str(s) for n, s in select(g, _SWEPT_UNITS)} == UNITS
    assert not list(g.triples((None, KGAD.unit, None))), "units are qudt:hasUnit, not kgad:unit strings"
    units = set(g.objects(None, rdflib.URIRef("http://qudt.org/schema/qudt/hasUnit")))
    assert len(units) >= 10 and all(str(u).startswith("http://qudt.org/vocab/unit/") for u in units)
