"""Design resolution: values, their sources, bins, and refusals that name the range and constraint."""

from __future__ import annotations

import pytest

from kgad import kg
from kgad.pipeline.resolve import DesignError, bin_centre, resolve_design

GENERIC = {
    "length": {"lower": 0.03, "upper": 0.20, "default": 0.10},
    "force": {"lower": 0.5, "upper": 100.0, "default": 20.0},
    "friction": {"lower": 0.2, "upper": 1.6, "default": 0.8},
    "stroke": {"lower": 0.02, "upper": 0.15, "default": 0.10},
}


def test_bin_centres_tile_the_range():
    centres = [bin_centre(0.0, 1.0, 10, b) for b in range(10)]
    assert centres == pytest.approx([0.05 + 0.1 * b for b in range(10)])
    with pytest.raises(DesignError, match=r"parameter.bin=10 .* 0\.\.9"):
        bin_centre(0.0, 1.0, 10, 10)


def test_kg_on_uses_the_graph_recommendation_and_its_bounds():
    res = resolve_design(task="Egg", swept="force")
    graph = kg.load_graph()
    assert res.design == kg.recommend(graph, "egg")
    assert set(res.sources.values()) == {"graph"}
    assert res.bounds["force"].upper == pytest.approx(kg.object_spec(graph, "egg").damage_force)


def test_a_bin_is_placed_in_the_graph_range_given_the_others():
    res = resolve_design(task="Cube", swept="force", bin=0, n_bins=10)
    b = res.bounds["force"]
    assert res.design.force == pytest.approx(b.lower + 0.05 * (b.upper - b.lower))
    assert res.sources["force"] == "bin 0/10"


def test_value_above_the_damage_limit_is_refused_naming_value_range_and_constraint():
    with pytest.raises(DesignError) as err:
        resolve_design(task="Egg", swept="force", value=30.0)
    text = str(err.value)
    assert "force=30" in text and "25" in text and "damage" in text.lower()


def test_pinned_force_too_low_for_friction_is_refused_by_the_force_law():
    with pytest.raises(DesignError, match="(?i)force law"):
        resolve_design(task="Cube", swept="length", pinned={"force": 1.0})


def test_kg_off_uses_generic_defaults_and_ranges():
    res = resolve_design(task="Cube", swept="friction", bin=9, kg_bounds=False, kg_fixed=False, generic=GENERIC)
    assert res.sources["length"] == "default" and res.design.length == 0.10
    assert res.design.friction == pytest.approx(0.2 + 9.5 * (1.6 - 0.2) / 10)
    assert "generic" in res.bounds["friction"].upper_constraint


def test_overrides_are_reported_as_such():
    res = resolve_design(task="Gear", swept="length", value=0.07, pinned={"stroke": 0.09})
    assert res.design.length == 0.07 and res.design.stroke == 0.09
    assert res.sources["length"] == res.sources["stroke"] == "override"


def test_unknown_task_names_the_allowed_ones():
    with pytest.raises(ValueError, match="cube.*egg.*gear"):
        resolve_design(task="banana", swept="length")


def test_mechanism_fixed_alone_takes_the_graphs_values_and_the_generic_ranges():
    rec = kg.recommend(kg.load_graph(), "cube")
    res = resolve_design(task="Cube", swept="force", bin=9, kg_bounds=False, kg_fixed=True, generic=GENERIC)
    assert res.design.length == rec.length and res.design.stroke == rec.stroke  # the graph's values ...
    assert res.sources["length"] == "graph"
    assert res.design.force == pytest.approx(0.5 + 9.5 * (100.0 - 0.5) / 10)  # ... the bin over the generic range
    assert "generic" in res.bounds["force"].upper_constraint


def test_mechanism_bounds_alone_takes_the_graphs_range_around_the_generic_values():
    res = resolve_design(task="Cube", swept="force", bin=0, kg_bounds=True, kg_fixed=False, generic=GENERIC)
    assert res.sources["length"] == "default" and res.design.length == 0.10 and res.design.friction == 0.8
    b = res.bounds["force"]
    assert "generic" not in b.lower_constraint and "kgad:" in b.lower_constraint  # the graph's rule ...
    # ... given the generic friction: the force law needs F >= m (g + a) s / mu
    full = resolve_design(task="Cube", swept="force", bin=0)
    assert b.lower != pytest.approx(full.bounds["force"].lower)
    assert res.design.force == pytest.approx(b.lower + 0.05 * (b.upper - b.lower))


def test_mechanism_bounds_alone_moves_a_generic_default_the_graph_forbids_into_its_range():
    """The cube's generic 20 N cannot hold it by the force law at the generic friction: with
    bounds alone the default moves to the force law's lower end (no refusal, no infeasible
    simulation); a value the user pins is checked, never moved."""
    res = resolve_design(task="Cube", swept="length", kg_bounds=True, kg_fixed=False, generic=GENERIC)
    law = res.bounds["force"]
    assert "ForceLaw" in law.lower_constraint and law.lower > 20.0
    assert res.design.force == pytest.approx(law.lower)
    assert res.sources["force"].startswith("default 20 moved into the graph's range")
    assert res.design.friction == 0.8 and res.sources["friction"] == "default"  # inside its range: kept
    with pytest.raises(DesignError, match=r"design.force: force=20 N is below the feasible range"):
        resolve_design(task="Cube", swept="length", kg_bounds=True, kg_fixed=False, generic=GENERIC,
                       pinned={"force": 20.0})
