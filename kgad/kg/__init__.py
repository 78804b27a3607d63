"""The kgad knowledge graph: what the design pipeline reads from it and writes to it.

Loading, object descriptions, parameter bounds, recommendations, the Hertz contact model, the
task-specific reward fields and the grasp strategy; ``store`` appends triples to a graph file
(locked, atomic, SHACL-checked).
"""

from kgad.kg import store
from kgad.kg.entities import best_pad_friction, gripper_constants, gripper_facts, pad_materials, task_names
from kgad.kg.graph import DEFAULT_PATH, KGAD, GraphError, ShapeError, Violation, curie, load_graph, validate
from kgad.kg.profiles import grasp_strategy, reward_weights
from kgad.kg.recommend import recommend, recommendation
from kgad.kg.rules import contact_model, design_bounds, feasible_bounds, object_spec, thresholds

__all__ = [
    "DEFAULT_PATH",
    "KGAD",
    "GraphError",
    "ShapeError",
    "Violation",
    "best_pad_friction",
    "contact_model",
    "curie",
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
    "store",
    "task_names",
    "thresholds",
    "validate",
]
