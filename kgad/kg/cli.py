"""``python -m kgad.kg COMMAND ...``: ask the knowledge graph, validate it, draw it, export it.

Commands (each takes ``--graph PATH``, a Turtle file or a folder of them; default: the shipped
graph). Where the answer is data, the last line of stdout is one JSON object; logs go to stderr.

  bounds task=cube parameter=force [length=.. force=.. friction=.. stroke=..]
        the feasible interval of one parameter given the others (default: the recommended
        design's values), with the binding constraint at each end
  recommend task=gear [--algorithm ppo] [--min-frames N] [--no-experience]
                           a mutually consistent design, with the source of each value
  query "SELECT ..."       a SPARQL SELECT or ASK over the graph
  validate                 SHACL validation; exit 1 with the violations listed if it fails
  show [--out DIR] [--layer L] [--task T]   the graph (or one layer's, one task's part) as a PNG and an
                           interactive HTML page (experience highlighted)
  export [--format cypher|neosemantics] [--out FILE]   for Neo4j users

Writing an experiment's optima back into the graph reads MLflow runs: ``python -m kgad.reports.writeback``.

Exit status: 0 done, 1 the graph is malformed or the question has no answer, 2 a bad command line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from kgad.console import stdout_to_stderr
from kgad.design import PARAMETERS


class UsageError(ValueError):
    """A bad command line (exit 2)."""


def _pairs(items: Sequence[str], allowed: Sequence[str]) -> dict[str, str]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or key not in allowed:
            raise UsageError(f"expected key=value with key one of {', '.join(allowed)}; got {item!r}")
        out[key] = value
    return out


def _float(key: str, value: str) -> float:
    try:
        number = float(value)
    except ValueError:
        raise UsageError(f"{key}={value!r} is not a number") from None
    if not math.isfinite(number):
        raise UsageError(f"{key}={value!r} is not allowed: it must be a finite number in SI units")
    return number


def _offline(sparql: str, namespaces: dict[str, Any]) -> Any:
    """The parsed query, refused if answering it would reach outside the graph: a ``SERVICE``
    (a remote endpoint) or a ``FROM`` / ``FROM NAMED`` dataset (rdflib would fetch it)."""
    from rdflib.plugins.sparql import prepareQuery
    from rdflib.plugins.sparql.algebra import traverse

    try:
        query = prepareQuery(sparql, initNs=namespaces)
    except Exception as exc:  # rdflib raises pyparsing errors on bad SPARQL
        raise UsageError(f"bad SPARQL: {exc}") from None
    if query.algebra.get("datasetClause"):
        raise UsageError("a FROM / FROM NAMED clause is not allowed: the query is answered over the graph "
                         "given by --graph alone, and nothing is fetched")
    remote: list[str] = []
    traverse(query.algebra, visitPre=lambda node: remote.append(str(node.get("term", "")))
             if getattr(node, "name", "") == "ServiceGraphPattern" else None)
    if remote:
        raise UsageError(f"SERVICE {remote[0]} is not allowed: the query is answered over the local graph "
                         f"alone, and no remote endpoint is called")
    return query


def cmd_bounds(args: argparse.Namespace) -> dict[str, Any]:
    from kgad import kg

    kv = _pairs(args.pairs, ["task", "parameter", *PARAMETERS])
    if "task" not in kv or "parameter" not in kv:
        raise UsageError("bounds needs task=NAME and parameter=NAME")
    if kv["parameter"] not in PARAMETERS:
        raise UsageError(f"parameter={kv['parameter']!r} is not allowed; allowed: {', '.join(PARAMETERS)}")
    graph = kg.load_graph(args.graph)
    rec = kg.recommendation(graph, kv["task"])
    given = {p: float(getattr(rec.design, p)) for p in PARAMETERS if p != kv["parameter"]}
    sources = {p: "recommended" for p in given}
    for p in PARAMETERS:
        if p in kv and p != kv["parameter"]:
            given[p], sources[p] = _float(p, kv[p]), "given"
    b = kg.feasible_bounds(graph, kv["task"], kv["parameter"], given)
    return {
        "task": kv["task"],
        "parameter": b.parameter,
        "lower": b.lower,
        "upper": b.upper,
        "lower_constraint": b.lower_constraint,
        "upper_constraint": b.upper_constraint,
        "empty": b.empty,
        "given": given,
        "given_sources": sources,
    }


def cmd_recommend(args: argparse.Namespace) -> dict[str, Any]:
    from kgad import kg

    kv = _pairs(args.pairs, ["task"])
    if "task" not in kv:
        raise UsageError("recommend needs task=NAME")
    graph = kg.load_graph(args.graph)
    rec = kg.recommendation(graph, kv["task"], use_experience=not args.no_experience, algorithm=args.algorithm,
                            min_frames=args.min_frames)
    bounds = kg.design_bounds(graph, kv["task"], rec.design)
    return {
        "task": kv["task"],
        "design": rec.design.as_dict(),
        "sources": rec.sources,
        "experience": rec.experience,
        "reward_weights": kg.reward_weights(graph, kv["task"]),
        "thresholds": kg.thresholds(graph, kv["task"]),
        "bounds": {
            p: {"lower": b.lower, "upper": b.upper, "lower_constraint": b.lower_constraint, "upper_constraint": b.upper_constraint}
            for p, b in bounds.items()
        },
    }


def cmd_query(args: argparse.Namespace) -> dict[str, Any]:
    from kgad import kg
    from kgad.kg.graph import NAMESPACES

    query = _offline(args.sparql, NAMESPACES)
    graph = kg.load_graph(args.graph)
    result = graph.query(query)
    if result.type == "ASK":
        return {"ask": bool(result.askAnswer)}
    if result.type != "SELECT":
        raise UsageError(f"only SELECT and ASK queries are answered here, not {result.type}")
    names = [str(v) for v in (result.vars or [])]
    rows = [[_json_term(graph, term) for term in row] for row in result]  # type: ignore[union-attr]
    return {"vars": names, "rows": rows, "count": len(rows)}


def _json_term(graph: Any, term: Any) -> Any:
    from rdflib import Literal
    from rdflib.term import URIRef

    from kgad.kg.graph import curie

    if term is None:
        return None
    if isinstance(term, Literal):
        value = term.toPython()
        return value if isinstance(value, bool | int | float | str) else str(term)
    if isinstance(term, URIRef):
        return curie(graph, term)
    return str(term)


def cmd_validate(args: argparse.Namespace) -> dict[str, Any]:
    from kgad import kg

    graph = kg.load_graph(args.graph, shacl=False)
    violations = kg.validate(graph)
    for v in violations:
        print(f"violation: {v}", file=sys.stderr)
    return {"conforms": not violations, "triples": len(graph), "violations": [v.as_dict() for v in violations]}


def cmd_show(args: argparse.Namespace) -> dict[str, Any]:
    from kgad import kg
    from kgad.kg.diagram import experience_nodes, layer_nodes, task_nodes
    from kgad.kg.draw import render_html, render_png

    graph = kg.load_graph(args.graph)
    out = Path(args.out)
    highlight = experience_nodes(graph)
    only = None
    try:
        if args.layer:
            only = layer_nodes(graph, args.layer)
        if args.task:
            near = task_nodes(graph, args.task)
            only = near if only is None else only & near
    except ValueError as err:
        raise UsageError(str(err)) from None
    stem = "-".join(["kgad-graph", *([args.task] if args.task else []), *args.layer])
    part = ", ".join([*([f"task {args.task}"] if args.task else []), *(f"{layer} layer" for layer in args.layer)])
    title = f"kgad knowledge graph{f': {part}' if part else ''}"
    png = render_png(graph, out / f"{stem}.png", highlight=highlight, only=only, title=title)
    html = render_html(graph, out / f"{stem}.html", highlight=highlight, only=only, title=title)
    return {"png": str(png), "html": str(html), "highlighted": len(highlight), "triples": len(graph)}


def cmd_export(args: argparse.Namespace) -> dict[str, Any]:
    from kgad import kg
    from kgad.kg.cypher import to_cypher, to_neosemantics_turtle

    graph = kg.load_graph(args.graph)
    text = to_cypher(graph) if args.format == "cypher" else to_neosemantics_turtle(graph)
    default = "kgad-graph.cypher" if args.format == "cypher" else "kgad-graph-n10s.ttl"
    path = Path(args.out or default)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return {"format": args.format, "file": str(path), "bytes": len(text.encode()), "triples": len(graph)}


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="python -m kgad.kg", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = top.add_subparsers(dest="command", required=True)

    def command(name: str, func: Any, help_: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_)
        p.add_argument("--graph", default=None, help="a Turtle file or a folder of *.ttl (default: the shipped graph)")
        p.set_defaults(func=func)
        return p

    command("bounds", cmd_bounds, "feasible interval of one parameter").add_argument("pairs", nargs="*")
    p = command("recommend", cmd_recommend, "a consistent design")
    p.add_argument("pairs", nargs="*")
    p.add_argument("--no-experience", action="store_true", help="ignore recorded design experience")
    p.add_argument("--algorithm", default=None, help="use only the experience of this learner (default: any)")
    p.add_argument("--min-frames", type=int, default=0,
                   help="use only experience whose runs trained at least this many frames (default 0)")
    command("query", cmd_query, "a SPARQL SELECT or ASK").add_argument("sparql")
    command("validate", cmd_validate, "SHACL validation")
    from kgad.kg.diagram import LAYERS

    p = command("show", cmd_show, "draw the graph (PNG of at most 2000 px + HTML)")
    p.add_argument("--out", default="outputs/kg")
    p.add_argument("--layer", action="append", default=[], choices=tuple(LAYERS),
                   help="draw only this layer's nodes (repeat for several)")
    p.add_argument("--task", default=None, help="draw only what the graph says about this task's object (e.g. egg)")
    p = command("export", cmd_export, "export for Neo4j")
    p.add_argument("--format", choices=("cypher", "neosemantics"), default="cypher")
    p.add_argument("--out", default=None)
    return top


def run_command(
    top: argparse.ArgumentParser, argv: Sequence[str] | None, prog: Callable[[argparse.Namespace], str]
) -> tuple[int, dict[str, Any] | None]:
    """Parse ``argv`` and run its command (``args.func``) with stdout kept for its JSON report:
    (0, report) done, (1, None) a malformed graph or no answer, (2, None) a bad command line; each
    error printed on stderr after ``prog(args)``."""
    from kgad.kg.graph import GraphError

    try:
        args = top.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return int(exc.code or 0), None
    try:
        with stdout_to_stderr():
            report = args.func(args)
    except UsageError as err:
        print(f"{prog(args)}: {err}", file=sys.stderr)
        return 2, None
    except (GraphError, ValueError, LookupError) as err:
        print(f"{prog(args)}: {type(err).__name__}: {err}", file=sys.stderr)
        return 1, None
    print(json.dumps(report, sort_keys=True, default=str), flush=True)
    return 0, report


def main(argv: Sequence[str] | None = None) -> int:
    code, report = run_command(parser(), argv, lambda args: f"kgad.kg {args.command}")
    if report is not None and "conforms" in report and not report["conforms"]:  # validate
        return 1
    return code
