"""The kgad knowledge graph: loading, object descriptions, parameter bounds, recommendations,
the Hertz contact model, the task-specific reward fields and the grasp strategy."""

from kgad.kg.graph import KGAD, GraphError, ShapeError, Violation, load_graph, validate
from kgad.kg.reasoning import (
    best_pad_friction,
    contact_model,
    design_bounds,
    feasible_bounds,
    grasp_strategy,
    gripper_constants,
    gripper_facts,
    object_spec,
    pad_materials,
    recommend,
    recommendation,
    reward_weights,
    task_names,
    thresholds,
)

__all__ = [
    "KGAD",
    "GraphError",
    "ShapeError",
    "Violation",
    "best_pad_friction",
    "contact_model",
    "design_bounds",
    "feasible_bounds",
    "grasp_strategy",
    "gripper_constants",
    "gripper_facts",
    "load_graph",
    "object_spec",
    "pad_materials",
    "recommend",
    "recommendation",
    "reward_weights",
    "task_names",
    "thresholds",
    "validate",
]
