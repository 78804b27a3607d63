"""The extraction schema, spelled once: entity types, their IOB2 tags, and the relations.

``corpora/GUIDELINE.md`` says what each means.
"""

from __future__ import annotations

#: The entity types, in a fixed order (the tag vocabulary follows it).
ENTITY_TYPES: tuple[str, ...] = (
    "CATEGORY", "STRUCTURE", "FUNCTION", "PARAMETER", "CONSTRAINT", "MATERIAL", "CONTROL", "OBJECT",
)
#: The relations between a head and a tail entity of one sentence; ``NONE`` for a pair without one.
RELATIONS: tuple[str, ...] = (
    "IS_A", "HAS_PART", "HAS_PARAMETER", "HAS_FUNCTION", "CONSTRAINED_BY", "MADE_OF", "CONTROLLED_BY",
    "SUITABLE_FOR",
)
NONE = "NONE"
#: The relation classifier's labels: the relations, then NONE.
RELATION_LABELS: tuple[str, ...] = (*RELATIONS, NONE)
OUTSIDE = "O"
#: The IOB2 tags: O, then B- and I- of each type.
TAGS: tuple[str, ...] = (OUTSIDE, *(f"{p}-{t}" for t in ENTITY_TYPES for p in ("B", "I")))
#: The writing styles of the corpus's documents.
STYLES: tuple[str, ...] = ("handbook", "paper", "manual", "datasheet")
SPLITS: tuple[str, ...] = ("train", "dev", "test")
