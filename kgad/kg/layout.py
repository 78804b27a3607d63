"""Deterministic positions for drawing a graph (:func:`layout_positions`).

Each connected component is laid out on its own, and the components are packed beside the largest.
"""

from __future__ import annotations

import math
from typing import Any

import networkx as nx

__all__ = ["layout_positions"]

_LAYOUT_SEED = 7


def _pack(parts: list[dict[str, Any]], margin: float = 0.5) -> dict[str, tuple[float, float]]:
    """Place laid-out components: the largest at the left, the others stacked in columns to its
    right (largest first); then scale everything into [-1, 1]."""
    placed: dict[str, tuple[float, float]] = {}
    main = parts[0]
    for node, (px, py) in main["pos"].items():
        placed[node] = (px * main["radius"], py * main["radius"])
    top = max(main["radius"], 1.0)
    column_x, column_width, y = main["radius"] + margin, 0.0, top
    for part in parts[1:]:
        size = 2.0 * part["radius"]
        if y - size < -top and y < top:  # column full: start the next one
            column_x, column_width, y = column_x + column_width + margin, 0.0, top
        cx, cy = column_x + part["radius"], y - part["radius"]
        for node, (px, py) in part["pos"].items():
            placed[node] = (cx + px * part["radius"], cy + py * part["radius"])
        y -= size + margin
        column_width = max(column_width, size)
    xs = [p[0] for p in placed.values()]
    ys = [p[1] for p in placed.values()]
    mid_x, mid_y = (max(xs) + min(xs)) / 2, (max(ys) + min(ys)) / 2
    half = max(max(xs) - min(xs), max(ys) - min(ys)) / 2 or 1.0
    return {n: ((px - mid_x) / half, (py - mid_y) / half) for n, (px, py) in placed.items()}


#: Components up to this size get the Kamada-Kawai layout (even spacing by graph distance);
#: larger ones a seeded spring layout (Kamada-Kawai's cost grows with the square of the size).
_KAMADA_KAWAI_MAX = 300


def layout_positions(nodes: list[str], links: list[tuple[str, str]]) -> dict[str, tuple[float, float]]:
    """Deterministic positions in [-1, 1]: each connected component laid out on its own
    (Kamada-Kawai from a circle, or a seeded spring layout when large), its radius growing with the
    square root of its size, the components packed beside the largest."""
    whole = nx.Graph()
    whole.add_nodes_from(nodes)
    whole.add_edges_from(links)
    order = {n: i for i, n in enumerate(nodes)}
    components = sorted(
        (sorted(c, key=order.__getitem__) for c in nx.connected_components(whole)),
        key=lambda c: (-len(c), order[c[0]]),
    )
    parts = []
    for component in components:
        sub = nx.Graph()
        sub.add_nodes_from(component)
        sub.add_edges_from(
            sorted(whole.subgraph(component).edges(), key=lambda e: (order[e[0]], order[e[1]]))
        )
        if len(component) == 1:
            pos = {component[0]: (0.0, 0.0)}
        else:
            if len(component) <= _KAMADA_KAWAI_MAX:
                raw = nx.kamada_kawai_layout(sub)
            else:
                raw = nx.spring_layout(
                    sub, seed=_LAYOUT_SEED, k=2.0 / math.sqrt(len(component)), iterations=100
                )
            pos = {n: (float(xy[0]), float(xy[1])) for n, xy in raw.items()}
        parts.append({"pos": pos, "radius": 0.5 * math.sqrt(len(component))})
    return _pack(parts) if parts else {}
