"""Task profiles from the graph: an object's reward-field overrides and grasp strategy.

The overrides come from kgad:RewardProfile nodes, the strategy from a kgad:GraspStrategy (its
phases and settings).
"""

from __future__ import annotations

import dataclasses

import rdflib
from rdflib.term import Identifier

from kgad.facts import GraspStrategy
from kgad.kg.graph import KGAD, GraphError, curie, node, number, prepare, rows, where
from kgad.kg.rules import context, fact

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
    ctx = context(graph, name)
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
                value = fact(ctx, weight, quantity, key)  # type: ignore[arg-type]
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
    ctx = context(graph, name)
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
