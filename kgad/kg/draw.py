"""Drawings of the knowledge graph: a PNG and a fully offline, interactive HTML page.

The PNG is drawn by matplotlib, the HTML page by vis-network from the pyvis package, in the
style of a knowledge-graph figure.

Both draw the :class:`kgad.kg.diagram.Drawing` of the graph: nodes coloured by kind, the
``highlight`` nodes (default: the ``kgad:DesignExperience`` write-back) drawn larger in
:data:`kgad.kg.diagram.HIGHLIGHT_COLOR`. Deterministic: the same graph gives the same picture.
"""

from __future__ import annotations

import html
import json
import math
from collections import defaultdict
from collections.abc import Iterable
from importlib import resources
from pathlib import Path
from typing import Any

import rdflib
from rdflib.term import Node

from kgad.kg.diagram import (
    EDGE_COLOR,
    HIGHLIGHT_COLOR,
    KIND_COLORS,
    KIND_NAMES,
    Drawing,
    make_drawing,
    node_hover,
    node_size,
    node_text,
)

__all__ = ["render_html", "render_png"]

_MAX_HOT_LABELS = 40  # more highlighted edges than this are drawn without their names in the PNG


def _colour(drawing: Drawing, term: Node) -> str:
    return HIGHLIGHT_COLOR if term in drawing.highlighted else KIND_COLORS[drawing.kind[term]]


def render_png(
    graph: rdflib.Graph,
    path: str | Path,
    highlight: Iterable[Node] | None = None,
    title: str = "kgad knowledge graph",
    *,
    edge_labels: bool = False,
    collapse: bool = True,
    dpi: int = 150,
    only: set[Node] | None = None,
    max_pixels: int = 2000,
) -> Path:
    """Draw the graph as a PNG (matplotlib's Agg canvas; seeded spring layout, so deterministic).

    Nodes are coloured by kind (:data:`KIND_COLORS`: class, design parameter, rule, task object,
    material, quantity, other instance, design experience, blank node); vocabulary nodes are left out
    and, with ``collapse``, rule inputs are drawn as arcs rule -> quantity (see
    :func:`~kgad.kg.diagram.make_drawing`). Nodes in ``highlight`` (default:
    :func:`~kgad.kg.diagram.experience_nodes`; pass ``()`` for none) and their edges are drawn larger in :data:`HIGHLIGHT_COLOR`, with relation names on those edges (up to 40 of
    them; on every edge with ``edge_labels``). ``only``: draw that part of the graph (a layer's,
    a task's). The PNG is at most ``max_pixels`` on its longer side. Parent folders are created;
    returns the written path.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    drawing = make_drawing(graph, highlight, collapse, only)
    split = drawing.split
    xs = [x for x, _ in drawing.pos.values()] or [0.0]
    ys = [y for _, y in drawing.pos.values()] or [0.0]
    span_x, span_y = max(xs) - min(xs) + 0.2, max(ys) - min(ys) + 0.2
    side = min(7.0 + 0.8 * math.sqrt(max(len(drawing.nodes), 1)), 40.0)
    fig = Figure(figsize=(side, max(side * span_y / span_x, 4.0) + 0.6))
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.005, 0.005, 0.99, 0.95))
    ax.set_axis_off()
    ax.set_aspect("equal")
    ax.set_xlim(min(xs) - 0.1, max(xs) + 0.1)
    ax.set_ylim(min(ys) - 0.1, max(ys) + 0.1)
    fig.suptitle(title, fontsize=14)

    base = 90.0  # marker area (points^2) of an ordinary node
    arrow = 0.008  # arrow head length in layout units (the layout spans [-1, 1])
    for hot in (False, True):
        chosen = [a for a in drawing.arcs if drawing.is_hot(a) == hot]
        if not chosen:
            continue
        segments, heads = [], []
        for arc in chosen:
            (x0, y0), (x1, y1) = drawing.pos[arc.source], drawing.pos[arc.target]
            length = math.hypot(x1 - x0, y1 - y0) or 1.0
            ux, uy = (x1 - x0) / length, (y1 - y0) / length
            gap = 0.008 * math.sqrt(node_size(drawing, arc.target))  # stop at the target's marker
            tx, ty = x1 - ux * gap, y1 - uy * gap
            bx, by = tx - ux * arrow, ty - uy * arrow
            segments.append([(x0, y0), (bx, by)])
            w = arrow * 0.4
            heads.append([(tx, ty), (bx - uy * w, by + ux * w), (bx + uy * w, by - ux * w)])
        colour = HIGHLIGHT_COLOR if hot else EDGE_COLOR
        alpha, zorder = (0.95, 2) if hot else (0.55, 1)
        ax.add_collection(
            LineCollection(
                segments, colors=colour, linewidths=1.6 if hot else 0.5, alpha=alpha, zorder=zorder
            )
        )
        ax.add_collection(
            PolyCollection(heads, facecolors=colour, edgecolors="none", alpha=alpha, zorder=zorder)
        )
        if edge_labels or (hot and len(chosen) <= _MAX_HOT_LABELS):
            for arc in chosen:
                (x0, y0), (x1, y1) = drawing.pos[arc.source], drawing.pos[arc.target]
                ax.text(
                    (x0 + x1) / 2,
                    (y0 + y1) / 2,
                    arc.name,
                    fontsize=6 if hot else 4,
                    color=colour,
                    ha="center",
                    va="center",
                    zorder=4,
                    clip_on=True,
                )

    kinds_present = []
    for kind in KIND_COLORS:
        members = [n for n in drawing.nodes if drawing.kind[n] == kind and n not in drawing.highlighted]
        if members:
            kinds_present.append(kind)
            ax.scatter(
                [drawing.pos[n][0] for n in members],
                [drawing.pos[n][1] for n in members],
                s=[base * node_size(drawing, n) for n in members],
                c=KIND_COLORS[kind],
                edgecolors="white",
                linewidths=0.6,
                zorder=3,
            )
    hot_nodes = [n for n in drawing.nodes if n in drawing.highlighted]
    if hot_nodes:
        ax.scatter(
            [drawing.pos[n][0] for n in hot_nodes],
            [drawing.pos[n][1] for n in hot_nodes],
            s=base * node_size(drawing, hot_nodes[0]),
            c=HIGHLIGHT_COLOR,
            edgecolors="black",
            linewidths=1.0,
            zorder=5,
        )
    for n in drawing.nodes:
        text = node_text(split, n)
        if not text:
            continue
        x, y = drawing.pos[n]
        hot = n in drawing.highlighted
        small = drawing.kind[n] == "blank"
        ax.text(
            x,
            y - (0.0 if small else 0.012 * math.sqrt(node_size(drawing, n))),
            text,
            fontsize=8 if hot else (4 if small else 6),
            fontweight="bold" if hot else "normal",
            color="black",
            ha="center",
            va="center" if small else "top",
            zorder=6,
            clip_on=True,
        )

    handles = [
        Line2D([], [], marker="o", linestyle="", markersize=7, markerfacecolor=KIND_COLORS[k],
               markeredgecolor="white", label=KIND_NAMES[k])
        for k in kinds_present
    ]  # fmt: skip
    if hot_nodes:
        handles.append(
            Line2D([], [], marker="o", linestyle="", markersize=9, markerfacecolor=HIGHLIGHT_COLOR,
                   markeredgecolor="black", label="highlighted (updated results)")
        )  # fmt: skip
    if handles:
        ax.legend(handles=handles, loc="lower right", fontsize=8, frameon=True, framealpha=0.85)
    width, height = fig.get_size_inches()
    scaled = min(float(dpi), max_pixels / max(width, height))  # at most max_pixels on its longer side
    fig.savefig(out, dpi=scaled, format="png", metadata={"Software": None})
    return out


_VIS_DIR = ("lib", "vis-9.1.2")


def _vis_assets() -> tuple[str, str]:
    """vis-network's JavaScript and CSS as shipped inside the installed pyvis package (no network)."""
    folder = resources.files("pyvis").joinpath(*_VIS_DIR)
    js = folder.joinpath("vis-network.min.js").read_text(encoding="utf-8")
    css = folder.joinpath("vis-network.css").read_text(encoding="utf-8")
    # never let the inlined code close its own element early
    return js.replace("</script", "<\\/script"), css.replace("</style", "<\\/style")


def _json_for_script(data: object) -> str:
    """JSON safe inside a ``<script>`` element (no ``<``, ``>`` or ``&`` characters)."""
    text = json.dumps(data, ensure_ascii=True, sort_keys=True, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


_HTML = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>{css}</style>
<style>
body {{ margin: 0; font-family: Helvetica, Arial, sans-serif; }}
h1 {{ font-size: 18px; margin: 8px 12px 4px; }}
#kgad-legend {{ margin: 0 12px 6px; font-size: 12px; }}
#kgad-legend span.kind {{ display: inline-block; margin-right: 14px; }}
#kgad-legend span.swatch {{ display: inline-block; width: 11px; height: 11px; border-radius: 50%;
  margin-right: 4px; vertical-align: middle; }}
#kgad-graph {{ width: 100%; height: calc(100vh - 70px); border-top: 1px solid #ddd; }}
div.vis-tooltip {{ white-space: pre-line; max-width: 48em; font-size: 12px; }}
</style>
<script>{js}</script>
</head>
<body>
<h1>{title}</h1>
<div id="kgad-legend">{legend}</div>
<div id="kgad-graph"></div>
<script type="application/json" id="kgad-data">{data}</script>
<script>
(function () {{
  var data = JSON.parse(document.getElementById("kgad-data").textContent);
  new vis.Network(document.getElementById("kgad-graph"),
    {{nodes: new vis.DataSet(data.nodes), edges: new vis.DataSet(data.edges)}}, data.options);
}})();
</script>
</body>
</html>
"""


def render_html(
    graph: rdflib.Graph,
    path: str | Path,
    highlight: Iterable[Node] | None = None,
    title: str = "kgad knowledge graph",
    *,
    edge_labels: bool = True,
    collapse: bool = True,
    only: set[Node] | None = None,
) -> Path:
    """Write an interactive, fully offline HTML drawing (vis-network, inlined from pyvis's package files).

    Same nodes, kinds, colours, highlight and layout as :func:`render_png` (positions fixed, physics
    off: drag to rearrange, scroll to zoom). Hovering a node shows its curie, label, types and
    literals; hovering an edge its predicate's curie; edges are labelled with the relation's local
    name (all edges with ``edge_labels``, else only highlighted ones). The node and edge data sit in
    ``<script type="application/json" id="kgad-data">``. No CDN or other remote reference is written.
    Parent folders are created; returns the written path.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    drawing = make_drawing(graph, highlight, collapse, only)
    split = drawing.split
    index = {n: i for i, n in enumerate(drawing.nodes)}
    scale = 70.0 * math.sqrt(max(len(drawing.nodes), 1))
    nodes = []
    for n in drawing.nodes:
        hot = n in drawing.highlighted
        small = drawing.kind[n] == "blank"
        x, y = drawing.pos[n]
        nodes.append(
            {
                "id": index[n],
                "uri": split.uri(n),
                "label": node_text(split, n),
                "title": node_hover(split, n),
                "kind": drawing.kind[n],
                "highlighted": hot,
                "color": _colour(drawing, n),
                "shape": "dot",
                "size": round(10.0 * node_size(drawing, n), 2),
                "borderWidth": 3 if hot else 1,
                "font": {"size": 18 if hot else (9 if small else 13)},
                "x": round(x * scale, 1),
                "y": round(-y * scale, 1),
            }
        )
    edges = []
    seen: dict[tuple[int, int], int] = defaultdict(int)
    for arc in drawing.arcs:
        hot = drawing.is_hot(arc)
        pair = (index[arc.source], index[arc.target])
        nth = seen[pair]
        seen[pair] += 1
        edge: dict[str, Any] = {
            "from": pair[0],
            "to": pair[1],
            "title": arc.title,
            "predicate": str(arc.predicate),
            "arrows": "to",
            "color": {"color": HIGHLIGHT_COLOR if hot else EDGE_COLOR},
            "width": 2.5 if hot else 0.8,
            "highlighted": hot,
            "font": {
                "size": 11 if hot else 8,
                "color": HIGHLIGHT_COLOR if hot else "#666666",
                "strokeWidth": 3,
            },
        }
        if edge_labels or hot:
            edge["label"] = arc.name
        if nth:
            edge["smooth"] = {"enabled": True, "type": "curvedCW", "roundness": round(0.15 * nth, 2)}
        edges.append(edge)
    options = {
        "physics": {"enabled": False},
        "interaction": {"hover": True, "tooltipDelay": 120, "multiselect": True},
        "edges": {"smooth": False},
        "nodes": {"font": {"face": "Helvetica, Arial, sans-serif"}},
    }
    kinds = [
        k
        for k in KIND_COLORS
        if any(drawing.kind[n] == k and n not in drawing.highlighted for n in drawing.nodes)
    ]
    legend = [
        f'<span class="kind"><span class="swatch" style="background:{KIND_COLORS[k]}"></span>'
        f"{html.escape(KIND_NAMES[k])}</span>"
        for k in kinds
    ]
    if drawing.highlighted:
        legend.append(
            f'<span class="kind"><span class="swatch" style="background:{HIGHLIGHT_COLOR}"></span>'
            "highlighted (updated results)</span>"
        )
    js, css = _vis_assets()
    text = _HTML.format(
        title=html.escape(title),
        css=css,
        js=js,
        legend="".join(legend),
        data=_json_for_script({"nodes": nodes, "edges": edges, "options": options}),
    )
    out.write_text(text, encoding="utf-8")
    return out
