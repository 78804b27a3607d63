"""Each mechanics rule of the shipped graph against a hand computation from the graph's own facts."""

from __future__ import annotations

import math

import pytest

from kgad.kg import KGAD, contact_model, feasible_bounds, load_graph

G = 9.81


@pytest.fixture(scope="module")
def graph():
    return load_graph()


def fact(graph, subject, prop) -> float:
    return float(graph.value(subject, prop).toPython())


@pytest.fixture(scope="module")
def facts(graph):
    gripper = next(graph.subjects(KGAD.fingerWidth, None))
    finger = graph.value(gripper, KGAD.fingerMaterial)
    return {
        "b": fact(graph, gripper, KGAD.fingerWidth),
        "h": fact(graph, gripper, KGAD.fingerThickness),
        "s": fact(graph, gripper, KGAD.safetyFactor),
        "a": fact(graph, gripper, KGAD.designAcceleration),
        "tol": fact(graph, gripper, KGAD.tipDeflectionTolerance),
        "f": fact(graph, gripper, KGAD.graspFraction),
        "clear": fact(graph, gripper, KGAD.clearancePerSide),
        "palm": fact(graph, gripper, KGAD.palmSafetyDistance),
        "E": fact(graph, finger, KGAD.elasticModulus),
        "sigma": fact(graph, finger, KGAD.allowableStress),
    }


def test_force_law_lower_bound(graph, facts):
    # cube: 1.5 kg, F >= m (g + a) s / mu
    b = feasible_bounds(graph, "cube", "force", {"friction": 0.5, "length": 0.06, "stroke": 0.1})
    assert b.lower == pytest.approx(1.5 * (G + facts["a"]) * facts["s"] / 0.5)
    assert "kgad:ForceLaw" in b.lower_constraint


def test_stiffness_bounds_length_above(graph, facts):
    # cube at F = 80 N: L <= (3 E I tol / (F/2))^(1/3), I = b h^3 / 12; stress (6 F/2 L / (b h^2)) is far looser
    inertia = facts["b"] * facts["h"] ** 3 / 12
    expected = (3 * facts["E"] * inertia * facts["tol"] / 40.0) ** (1 / 3)
    b = feasible_bounds(graph, "cube", "length", {"force": 80.0, "friction": 0.7, "stroke": 0.1})
    assert b.upper == pytest.approx(expected)
    assert "kgad:FingerStiffness" in b.upper_constraint
    stress_limit = facts["sigma"] * facts["b"] * facts["h"] ** 2 / (6 * 40.0)
    assert stress_limit > expected  # for this finger section stiffness, not strength, binds


def test_bending_stress_rules(graph, facts):
    # sigma = 6 (F/2) L / (b h^2) <= sigma_allow, from the finger material (not the object's)
    from kgad.kg.rules import _evaluate
    from kgad.kg.rules import context as _context

    ctx = _context(graph, "gear")  # the gear's 45 steel states a different allowable stress
    length_max = _evaluate(ctx, KGAD.FingerBendingStress, "max_length_for_stress", {"force": 80.0})
    assert length_max == pytest.approx(facts["sigma"] * facts["b"] * facts["h"] ** 2 / (6 * 40.0))
    force_max = _evaluate(ctx, KGAD.FingerBendingStressForce, "max_force_for_stress", {"length": 0.1})
    assert force_max == pytest.approx(2 * facts["sigma"] * facts["b"] * facts["h"] ** 2 / (6 * 0.1))


def test_stiffness_bounds_force_above(graph, facts):
    # F <= 2 k tol with k = 3 E I / L^3 at L = 0.15 m
    inertia = facts["b"] * facts["h"] ** 3 / 12
    k = 3 * facts["E"] * inertia / 0.15**3
    b = feasible_bounds(graph, "cube", "force", {"friction": 0.7, "length": 0.15, "stroke": 0.1})
    assert b.upper == pytest.approx(2 * k * facts["tol"])
    assert "kgad:FingerStiffnessForce" in b.upper_constraint


def test_anti_overturning_moment(graph, facts):
    # a tall block: the overturning rule F >= 3 s m a e / (mu X), e = H (1 - f) / 2, is evaluated
    # from the graph; for the cube (H = 0.08) it is looser than the force law (ratio 3 a e / ((g+a) X))
    from kgad.kg.rules import _evaluate
    from kgad.kg.rules import context as _context

    ctx = _context(graph, "cube")
    e = 0.08 * (1 - facts["f"]) / 2
    value = _evaluate(ctx, KGAD.AntiOverturning, "min_force_for_overturning", {"friction": 0.5})
    assert value == pytest.approx(3 * facts["s"] * 1.5 * facts["a"] * e / (0.5 * facts["b"]))
    law = 1.5 * (G + facts["a"]) * facts["s"] / 0.5
    assert value / law == pytest.approx(3 * facts["a"] * e / ((G + facts["a"]) * facts["b"]))
    # the egg is held at its equator: no lever arm
    egg = _context(graph, "egg")
    assert _evaluate(egg, KGAD.AntiOverturning, "min_force_for_overturning", {"friction": 0.5}) == 0.0


def test_anti_overturning_binds_for_a_tall_object(graph, tmp_path):
    # a 0.3 m tall, 0.5 kg bar: e = 0.3 x 0.5 / 2 = 0.075 m, so 3 a e / ((g + a) X) = 2.6 > 1
    text = (
        "@prefix kgad: <https://kgad.dev/ontology#> . @prefix xsd: <http://www.w3.org/2001/XMLSchema#> .\n"
        "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n"
        'kgad:Bar a kgad:GraspObject ; rdfs:label "Bar" ; kgad:shape "box" ; kgad:mass "0.5"^^xsd:double ;\n'
        '  kgad:sizeX "0.03"^^xsd:double ; kgad:sizeY "0.03"^^xsd:double ; kgad:sizeZ "0.3"^^xsd:double ;\n'
        "  kgad:hasMaterial kgad:AluminiumAlloy .\n"
    )
    from kgad.kg.graph import DEFAULT_PATH

    for f in DEFAULT_PATH.glob("*.ttl"):
        (tmp_path / f.name).write_text(f.read_text())
    (tmp_path / "bar.ttl").write_text(text)
    g = load_graph(tmp_path)
    b = feasible_bounds(g, "bar", "force", {"friction": 0.5, "length": 0.16, "stroke": 0.05})
    assert "kgad:AntiOverturning" in b.lower_constraint
    s, a, x = 2.0, 3.0, 0.02
    assert b.lower == pytest.approx(3 * s * 0.5 * a * 0.075 / (0.5 * x))
    f = feasible_bounds(g, "bar", "friction", {"force": 30.0, "length": 0.16, "stroke": 0.05})
    assert "kgad:AntiOverturningFriction" in f.lower_constraint
    assert f.lower == pytest.approx(3 * s * 0.5 * a * 0.075 / (30.0 * x))


def test_geometric_feasibility(graph, facts):
    # stroke >= width + 2 clearance; length >= palm distance + f x height (egg 0.042 across and tall)
    s = feasible_bounds(graph, "egg", "stroke", {"force": 5.0, "friction": 0.6, "length": 0.06})
    assert s.lower == pytest.approx(0.042 + 2 * facts["clear"])
    length = feasible_bounds(graph, "egg", "length", {"force": 5.0, "friction": 0.6, "stroke": 0.08})
    assert length.lower == pytest.approx(facts["palm"] + facts["f"] * 0.042)


def test_hertz_pressure_force_limit(graph):
    # egg: p0 of each jaw (F/2) <= damage pressure; F = 2 pi^3 R^2 p^3 / (6 E*^2), with the
    # graph's own contact model; far above the damage force for soft pads (which binds instead)
    model = contact_model(graph, "egg")
    from kgad.kg.rules import _evaluate
    from kgad.kg.rules import context as _context

    value = _evaluate(_context(graph, "egg"), KGAD.HertzContactForce, "max_force_for_pressure", {})
    expected = 2 * math.pi**3 * model.radius**2 * model.damage_pressure**3 / (6 * model.e_star**2)
    assert value == pytest.approx(expected)
    from kgad.mechanics import hertz_peak_pressure

    assert hertz_peak_pressure(value / 2, model.radius, model.e_star) == pytest.approx(model.damage_pressure)
    b = feasible_bounds(graph, "egg", "force", {"friction": 0.6, "length": 0.06, "stroke": 0.06})
    assert b.upper == pytest.approx(25.0) and "kgad:DamageLimit" in b.upper_constraint
