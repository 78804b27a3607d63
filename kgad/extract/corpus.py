"""The corpus: raw documents cleaned, annotations checked, and the NER and relation files written.

Raw documents are cleaned into sentences, annotated sentences parsed and checked, and the NER
(CoNLL) and relation (JSONL) files written per split.

- ``corpora/raw/<doc>.txt``: a document as written, with what real documents carry around the
  text (covers, contents, abstracts, acknowledgements, references, standard numbers, figure and
  table captions, page furniture, citation markers, line-end hyphenation).
- :func:`clean` applies the paper's cleaning (its 3.2.1): the non-textual matter is removed and the
  main text is left as sentences, one a line (``corpora/cleaned/<doc>.txt``).
- ``corpora/annotated/<doc>.ann``: those sentences with their entities and relations
  (``corpora/GUIDELINE.md``); :func:`check` refuses any that do not fit.
- :func:`build` writes ``corpora/ner/<split>.conll`` and ``corpora/re/<split>.jsonl``, split by
  document (``corpora/splits.json``), and the counts per type.
"""

from __future__ import annotations

import json
import re
import unicodedata
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from itertools import permutations
from pathlib import Path

from kgad.extract.schema import ENTITY_TYPES, NONE, OUTSIDE, RELATION_LABELS, RELATIONS, SPLITS, STYLES, TAGS

CORPORA = Path(__file__).resolve().parent.parent.parent / "corpora"

# ---------------------------------------------------------------- tokens

_TOKEN = re.compile(r"\d+(?:[.,]\d+)*|\w+(?:[-'’]\w+)*|[^\w\s]")


def tokenize(text: str) -> list[tuple[str, int, int]]:
    """The tokens of a sentence with their character offsets (start, end exclusive): numbers
    with their decimals, words with their inner hyphens and apostrophes, and each other symbol."""
    return [(m.group(), m.start(), m.end()) for m in _TOKEN.finditer(text)]


# ---------------------------------------------------------------- cleaning

#: Sections dropped with their body (a heading naming one, to the next heading).
DROPPED_SECTIONS = ("contents", "table of contents", "acknowledgements", "acknowledgments", "abstract",
                    "references", "bibliography", "preface", "foreword", "index", "revision history",
                    "about this manual", "about the authors", "copyright", "keywords")
#: Sections after which nothing is main text (the appendix and what follows it).
FINAL_SECTIONS = ("appendix", "annex", "appendices")
_HEADING = re.compile(r"^(?:(?:chapter|section|part)\s+\w+[.:]?\s*|\d+(?:\.\d+)*\.?\s+|[IVX]+\.\s+)?"
                      r"(?P<title>[A-Za-z][^.!?]{0,80})$", re.IGNORECASE)
_NUMBERED = re.compile(r"^(?:(?:chapter|section|part)\s+\w+|\d+(?:\.\d+)*\.?|[IVX]+\.)\s+\S", re.IGNORECASE)
_CAPTION = re.compile(r"^(?:fig(?:ure)?\.?|table|tab\.|chart|photo)\s*\d+[\w.-]*", re.IGNORECASE)
_FURNITURE = re.compile(r"^(?:page\s+\d+(?:\s+of\s+\d+)?|-?\s*\d+\s*-?|\d+\s*/\s*\d+)$", re.IGNORECASE)
_STANDARD_FRONT = re.compile(r"^(?:standard\s+(?:no\.?|number)|issued\s+by|issuing\s+(?:body|organi[sz]ation)|"
                             r"published|publication\s+date|date\s+of\s+issue|document\s+(?:no\.?|number)|"
                             r"doc\.\s*no\.?|revision|rev\.|isbn|doi|copyright|©|\(c\)|all rights reserved|"
                             r"received|accepted|corresponding author|e-?mail)\b", re.IGNORECASE)
_CITATION = re.compile(r"\s*\[(?:\d+(?:\s*[,–-]\s*\d+)*)\]")
_FIG_REF = re.compile(r"\s*\((?:see\s+)?(?:fig(?:ure)?s?\.?|table|tab\.|eq(?:uation)?s?\.?)\s*[\w.,–-]+\)",
                      re.IGNORECASE)
_BULLET = re.compile(r"^(?:[-•*▪◦]|\d+[.)]|[a-z]\))\s+")
_TABLE_ROW = re.compile(r"\|.*\||\t\S.*\t")
_ABBREVIATIONS = ("e.g.", "i.e.", "fig.", "figs.", "eq.", "eqs.", "approx.", "etc.", "vs.", "no.", "cf.", "al.",
                  "ca.", "min.", "max.", "resp.", "incl.", "dia.", "nom.")
_QUOTES = str.maketrans({"\u2018": "'", "\u2019": "'", "\u201c": '"', "\u201d": '"', "\u00a0": " ", "\u202f": " ",
                         "\u00ad": ""})


def _normal(line: str) -> str:
    return re.sub(r"[ \t]+", " ", unicodedata.normalize("NFKC", line.translate(_QUOTES))).strip()


def _heading_name(line: str) -> str | None:
    """The lower-cased title of a heading line, or None: a short line without a closing period
    that is numbered ("2.1 Finger design"), in capitals, or a lone title of a known section."""
    match = _HEADING.match(line)
    if not match or len(line.split()) > 10 or line.endswith((",", ";", ":")):
        return None
    title = match.group("title").strip().lower()
    if _NUMBERED.match(line) or line.isupper() or title in DROPPED_SECTIONS + FINAL_SECTIONS \
            or title.split(" ")[0] in FINAL_SECTIONS:
        return title
    if line.istitle() and len(line.split()) <= 6:  # "Finger Design"
        return title
    return None


def _paragraphs(text: str) -> list[str]:
    """The main text's paragraphs and list items, with the front and back matter removed."""
    lines = [_normal(line) for line in text.splitlines()]
    counts = Counter(line for line in lines if line)
    running = {line for line, n in counts.items() if n >= 3 and len(line) < 80}  # running headers, footers
    # the cover ends at the first numbered heading or named front-matter section (else at the
    # first heading of any kind): the title page, the authors and the like before it are no text
    headings = [(i, _heading_name(line)) for i, line in enumerate(lines) if line and line not in running]
    headings = [(i, t) for i, t in headings if t is not None]
    anchors = [i for i, t in headings if _NUMBERED.match(lines[i]) or t in DROPPED_SECTIONS or t == "introduction"]
    body_start = anchors[0] if anchors else (headings[0][0] if headings else 0)
    out: list[str] = []
    current: list[str] = []
    dropping = False

    def flush() -> None:
        if current:
            out.append(" ".join(current))
            current.clear()

    for line in lines[body_start:]:
        if not line:
            flush()
            continue
        named = _heading_name(line)
        if named in DROPPED_SECTIONS:  # e.g. "Revision history" starts a section, not a front-matter line
            flush()
            dropping = True
            continue
        if line in running or _FURNITURE.match(line) or _CAPTION.match(line) or _TABLE_ROW.search(line) \
                or _STANDARD_FRONT.match(line):
            flush()
            continue
        if line.lower().startswith("keywords"):
            flush()
            continue
        title = _heading_name(line)
        if title is not None:
            flush()
            if title in FINAL_SECTIONS or title.split(" ")[0] in FINAL_SECTIONS:
                break
            dropping = title in DROPPED_SECTIONS or re.sub(r"^\S+\s+", "", title) in DROPPED_SECTIONS
            continue
        if dropping:
            continue
        if _BULLET.match(line):
            flush()
            current.append(_BULLET.sub("", line))
            continue
        if current and current[-1].endswith("-") and line[:1].islower():  # "grip-" / "per"
            current[-1] = current[-1][:-1] + line
            continue
        current.append(line)
    flush()
    return out


def sentences(paragraph: str) -> list[str]:
    """A paragraph cut into sentences at . ! ? before a capital or a digit, not after an
    abbreviation, an initial or a decimal point."""
    paragraph = _FIG_REF.sub("", _CITATION.sub("", paragraph))
    paragraph = re.sub(r"\s+([.,;:])", r"\1", paragraph)
    pieces, start = [], 0
    for match in re.finditer(r"[.!?](?=\s+[\"(]?[A-Z0-9])", paragraph):
        end = match.end()
        before = paragraph[:end].rsplit(" ", 2)
        word = before[-1].lower()
        after_number = len(before) > 1 and re.fullmatch(r"\d+(?:[.,]\d+)*", before[-2]) is not None
        if word in _ABBREVIATIONS or (re.fullmatch(r"[a-z]\.", word) and not after_number):
            continue  # "e.g.", an initial ("A. Example"); a unit after a number ("2 N.") ends a sentence
        pieces.append(paragraph[start:end].strip())
        start = end
    pieces.append(paragraph[start:].strip())
    return [p for p in pieces if len(tokenize(p)) >= 3]


def clean(text: str) -> list[str]:
    """A raw document's main text as sentences, one string each (the paper's 3.2.1 cleaning)."""
    return [s for paragraph in _paragraphs(text) for s in sentences(paragraph)]


# ---------------------------------------------------------------- annotations


@dataclass(frozen=True)
class Span:
    start: int  #: first token
    end: int  #: one past the last token
    type: str
    text: str


@dataclass
class Sentence:
    doc: str
    line: int  #: line number in the .ann file
    text: str
    tokens: list[str]
    spans: list[Span]
    relations: dict[tuple[int, int], str] = field(default_factory=dict)  #: (head, tail) span index -> relation

    def tags(self) -> list[str]:
        """The IOB2 tag of each token."""
        tags = [OUTSIDE] * len(self.tokens)
        for s in self.spans:
            tags[s.start] = f"B-{s.type}"
            for i in range(s.start + 1, s.end):
                tags[i] = f"I-{s.type}"
        return tags

    def pairs(self) -> Iterable[tuple[Span, Span, str]]:
        """Every ordered pair of distinct entities with its relation (NONE if none is annotated)."""
        for (i, head), (j, tail) in permutations(enumerate(self.spans), 2):
            yield head, tail, self.relations.get((i, j), NONE)


@dataclass
class Document:
    name: str
    style: str
    sentences: list[Sentence]


class CorpusError(ValueError):
    """A corpus file that does not follow the guideline; the message names the file and line."""


_SPAN = re.compile(r"\[([^\[\]|]+)\|([A-Z_]+)\]")


def parse_sentence(line: str, where: str, doc: str = "", number: int = 0) -> Sentence:
    """One annotated sentence ``... [text|TYPE] ...`` with its spans on token boundaries."""
    text, marks, cursor = [], [], 0
    for match in _SPAN.finditer(line):
        text.append(line[cursor:match.start()])
        start = sum(map(len, text))
        text.append(match.group(1))
        if match.group(2) not in ENTITY_TYPES:
            raise CorpusError(f"{where}: unknown entity type {match.group(2)!r} (allowed: {', '.join(ENTITY_TYPES)})")
        marks.append((start, start + len(match.group(1)), match.group(2), match.group(1)))
        cursor = match.end()
    text.append(line[cursor:])
    plain = "".join(text)
    if "[" in plain or "]" in plain:
        raise CorpusError(f"{where}: a bracket that is no [text|TYPE] span")
    tokens = tokenize(plain)
    starts = {s: i for i, (_, s, _) in enumerate(tokens)}
    ends = {e: i + 1 for i, (_, _, e) in enumerate(tokens)}
    spans = []
    for start, end, kind, surface in marks:
        lead = len(surface) - len(surface.lstrip())
        trail = len(surface) - len(surface.rstrip())
        start, end = start + lead, end - trail
        if start not in starts or end not in ends:
            raise CorpusError(f"{where}: span {surface!r} does not fall on token boundaries "
                              f"(tokens: {' '.join(t for t, _, _ in tokens)})")
        spans.append(Span(starts[start], ends[end], kind, surface.strip()))
    return Sentence(doc, number, plain, [t for t, _, _ in tokens], spans)


def _find(sentence: Sentence, surface: str, where: str) -> int:
    name, _, nth = surface.partition("#")
    hits = [i for i, s in enumerate(sentence.spans) if s.text == name.strip()]
    if nth and (not nth.isdigit() or int(nth) < 1):
        raise CorpusError(f"{where}: {surface!r}: an occurrence is written {name.strip()}#1, #2, ... (a number >= 1)")
    k = int(nth) if nth else 1
    if len(hits) < k:
        raise CorpusError(f"{where}: {surface!r} names no entity of its sentence "
                          f"(its entities: {', '.join(s.text for s in sentence.spans) or 'none'})")
    if len(hits) > 1 and not nth:
        raise CorpusError(f"{where}: {name!r} occurs {len(hits)} times in its sentence: write {name}#1, {name}#2, ... by occurrence")
    return hits[k - 1]


def parse_ann(path: Path) -> Document:
    """An annotation file (``corpora/GUIDELINE.md``: header, sentences, ``@`` relation lines)."""
    header: dict[str, str] = {}
    sentences: list[Sentence] = []
    for number, raw in enumerate(path.read_text().splitlines(), 1):
        line = raw.strip()
        where = f"{path}:{number}"
        if not line:
            continue
        if line.startswith("#"):
            key, _, value = line[1:].partition(":")
            header[key.strip()] = value.strip()
            continue
        if line.startswith("@"):
            if not sentences:
                raise CorpusError(f"{where}: a relation line before any sentence")
            parts = [p.strip() for p in line[1:].split("|")]
            if len(parts) != 3:
                raise CorpusError(f"{where}: a relation line is '@ RELATION | head | tail', not {line!r}")
            relation, head, tail = parts
            if relation not in (*RELATIONS, NONE):
                raise CorpusError(f"{where}: unknown relation {relation!r} (allowed: {', '.join((*RELATIONS, NONE))})")
            sentence = sentences[-1]
            pair = (_find(sentence, head, where), _find(sentence, tail, where))
            if pair[0] == pair[1]:
                raise CorpusError(f"{where}: a relation between an entity and itself")
            if pair in sentence.relations or pair[::-1] in sentence.relations:
                raise CorpusError(f"{where}: the pair {head!r}, {tail!r} already has a relation")
            sentence.relations[pair] = relation
            continue
        sentences.append(parse_sentence(line, where, path.stem, number))
    name = header.get("doc", "")
    if name != path.stem:
        raise CorpusError(f"{path}: header 'doc: {name}' must be the file's name {path.stem!r}")
    if header.get("style") not in STYLES:
        raise CorpusError(f"{path}: header style {header.get('style')!r} is not one of {', '.join(STYLES)}")
    return Document(name, header["style"], sentences)


# ---------------------------------------------------------------- the whole corpus


def documents(root: Path = CORPORA, names: Iterable[str] | None = None) -> list[Document]:
    """Every annotated document (or those named), checked against its raw document's cleaned sentences."""
    docs = []
    files = sorted((root / "annotated").glob("*.ann")) if names is None else \
        [root / "annotated" / f"{n}.ann" for n in names]
    for ann in files:
        if not ann.is_file():
            raise CorpusError(f"no annotation file {ann}")
        doc = parse_ann(ann)
        raw = root / "raw" / f"{doc.name}.txt"
        if not raw.is_file():
            raise CorpusError(f"{ann}: no raw document {raw}")
        expected = clean(raw.read_text())
        got = [s.text for s in doc.sentences]
        for i, (want, have) in enumerate(zip(expected, got, strict=False)):
            if want != have:
                line = doc.sentences[i].line
                raise CorpusError(f"{ann}:{line}: sentence {i + 1} is not the cleaned text of {raw.name}:\n"
                                  f"  cleaned:   {want}\n  annotated: {have}")
        if len(expected) != len(got):
            raise CorpusError(f"{ann}: {len(got)} sentences, but {raw.name} cleans to {len(expected)}")
        docs.append(doc)
    return docs


def load_splits(root: Path = CORPORA) -> dict[str, str]:
    """Document name -> split, from ``corpora/splits.json`` (``{"train": [docs], ...}``)."""
    table = json.loads((root / "splits.json").read_text())
    unknown = set(table) - set(SPLITS)
    if unknown:
        raise CorpusError(f"{root / 'splits.json'}: unknown split {sorted(unknown)} (allowed: {', '.join(SPLITS)})")
    out: dict[str, str] = {}
    for split, names in table.items():
        for name in names:
            if name in out:
                raise CorpusError(f"{root / 'splits.json'}: {name!r} is in both {out[name]} and {split}")
            out[name] = split
    return out


def conll(sentences: Iterable[Sentence]) -> str:
    """CoNLL: ``token<TAB>tag`` a line, a blank line after each sentence."""
    return "".join("".join(f"{t}\t{g}\n" for t, g in zip(s.tokens, s.tags(), strict=True)) + "\n" for s in sentences)


def relation_lines(sentences: Iterable[Sentence]) -> str:
    """JSONL: one ordered entity pair of one sentence a line, with its relation."""
    out = []
    for s in sentences:
        for head, tail, relation in s.pairs():
            out.append(json.dumps({
                "tokens": s.tokens,
                "head": {"start": head.start, "end": head.end, "type": head.type},
                "tail": {"start": tail.start, "end": tail.end, "type": tail.type},
                "relation": relation, "doc": s.doc,
            }) + "\n")
    return "".join(out)


def counts(docs: list[Document], splits: dict[str, str]) -> dict[str, dict[str, dict[str, int]]]:
    """Per split: documents and sentences per style, entities per type, pairs per relation."""
    table: dict[str, dict[str, dict[str, int]]] = {
        s: {"documents": {}, "sentences": {}, "entities": {}, "relations": {}} for s in SPLITS}
    for doc in docs:
        split = table[splits[doc.name]]
        split["documents"][doc.style] = split["documents"].get(doc.style, 0) + 1
        split["sentences"][doc.style] = split["sentences"].get(doc.style, 0) + len(doc.sentences)
        for s in doc.sentences:
            for span in s.spans:
                split["entities"][span.type] = split["entities"].get(span.type, 0) + 1
            for _, _, rel in s.pairs():
                split["relations"][rel] = split["relations"].get(rel, 0) + 1
    return table


def build(root: Path = CORPORA) -> dict[str, dict[str, dict[str, int]]]:
    """Check the corpus and write the cleaned sentences, the NER and RE files of each split and
    ``corpora/counts.json``; return the counts."""
    docs = documents(root)
    splits = load_splits(root)
    missing = [d.name for d in docs if d.name not in splits]
    stale = sorted(set(splits) - {d.name for d in docs})
    if missing or stale:
        raise CorpusError(f"{root / 'splits.json'}: documents in no split: {missing}; named but not annotated: {stale}")
    (root / "cleaned").mkdir(exist_ok=True)
    for doc in docs:
        (root / "cleaned" / f"{doc.name}.txt").write_text("".join(s.text + "\n" for s in doc.sentences))
    (root / "ner").mkdir(exist_ok=True)
    (root / "re").mkdir(exist_ok=True)
    for split in SPLITS:
        part = [s for d in docs if splits[d.name] == split for s in d.sentences]
        (root / "ner" / f"{split}.conll").write_text(conll(part))
        (root / "re" / f"{split}.jsonl").write_text(relation_lines(part))
    table = counts(docs, splits)
    (root / "counts.json").write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
    readme = root / "README.md"
    if readme.is_file():
        from kgad.reports.readme import write_between

        write_between(readme, COUNTS_BEGIN, COUNTS_END, counts_markdown(table), "kgad.extract corpus")
    return table


COUNTS_BEGIN = "<!-- counts:begin (written by python -m kgad.extract corpus) -->"
COUNTS_END = "<!-- counts:end -->"


def counts_markdown(table: dict[str, dict[str, dict[str, int]]]) -> str:
    """The counts per split as Markdown tables: documents and sentences per style, entities per
    type, entity pairs per relation."""
    def block(title: str, key: str, labels: Iterable[str]) -> list[str]:
        rows = [f"| {title} | {' | '.join(SPLITS)} | all |", "|---|" + "---|" * (len(SPLITS) + 1)]
        for label in labels:
            cells = [table[s][key].get(label, 0) for s in SPLITS]
            rows.append(f"| {label} | {' | '.join(map(str, cells))} | {sum(cells)} |")
        cells = [sum(table[s][key].values()) for s in SPLITS]
        rows.append(f"| **all** | {' | '.join(map(str, cells))} | {sum(cells)} |")
        return rows

    out = [*block("documents (style)", "documents", STYLES), "", *block("sentences (style)", "sentences", STYLES), "",
           *block("entities (type)", "entities", ENTITY_TYPES), "",
           *block("entity pairs (relation)", "relations", (*RELATIONS, NONE))]
    return "\n".join(out)


# ---------------------------------------------------------------- reading the split files


def read_conll(path: Path) -> list[tuple[list[str], list[str]]]:
    """The (tokens, tags) of each sentence of a CoNLL file; a malformed line is refused by number."""
    sentences: list[tuple[list[str], list[str]]] = []
    tokens: list[str] = []
    tags: list[str] = []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            if tokens:
                sentences.append((tokens, tags))
                tokens, tags = [], []
            continue
        parts = line.split("\t")
        if len(parts) != 2:
            raise CorpusError(f"{path}:{number}: a CoNLL line is 'token<TAB>tag', not {line!r}")
        if parts[1] not in TAGS:
            raise CorpusError(f"{path}:{number}: unknown tag {parts[1]!r} (allowed: {', '.join(TAGS)})")
        tokens.append(parts[0])
        tags.append(parts[1])
    if tokens:
        sentences.append((tokens, tags))
    return sentences


def read_relations(path: Path) -> list[dict]:
    """The entity pairs of a relation JSONL file; a malformed line is refused by number."""
    out = []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            item = json.loads(line)
            n = len(item["tokens"])
            for side in ("head", "tail"):
                span = item[side]
                if not 0 <= span["start"] < span["end"] <= n or span["type"] not in ENTITY_TYPES:
                    raise ValueError(f"{side} {span} is not a span of the {n} tokens with a known type")
            if item["relation"] not in RELATION_LABELS:
                raise ValueError(f"relation {item['relation']!r} is not one of {', '.join(RELATION_LABELS)}")
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
            raise CorpusError(f"{path}:{number}: not a relation example ({err})") from None
        out.append(item)
    return out
