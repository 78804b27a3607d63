"""Relation classifiers over an entity pair of one sentence (9 labels: the 8 relations, NONE).

The input marks which pair is asked: typed markers around the head and the tail
(``<h:PARAMETER> finger length </h>``), and each word's distance to the head and to the tail
(position embeddings, clipped). Then:

- ``bilstm_att`` (the paper's, its eqs. 8-15): randomly initialised word embeddings and the two
  position embeddings into a BiLSTM (eq. 8, states h_i); a relation-based attention per relation
  k with a trainable relation embedding r_k and the sentence's global representation s_g (the
  mean of the h_i): e_ik = v^T tanh(W_h h_i + W_r r_k + W_g s_g), alpha_ik = softmax_i(e_ik),
  s_k = sum_i alpha_ik h_i (eqs. 9-12); relation gating g_k = sigmoid(W_z [s_g ; s_k] + b_z),
  u_k = g_k * tanh(W_1 s_g + b_1) + (1 - g_k) * tanh(W_2 s_k + b_2) (eqs. 13-14); each word's final
  representation h_i ; u_k (eq. 15), read at the head's and the tail's start markers, scores
  relation k; NONE is scored from the same words with s_g.
- ``bilstm`` (a baseline): the same input and BiLSTM, the head's and tail's markers and a max
  pool over the sentence into a linear classifier: no attention, no gating.
- ``bert`` (Zhou & Chen 2021's "improved baseline"): the packaged MiniLM BERT fine-tuned on the
  sentence with typed entity markers in punctuation, ``@ * parameter * finger length @`` around
  the head and ``# ^ structure ^ fingers #`` around the tail (words the vocabulary has, no new
  tokens), the head's and the tail's opening markers' states into a two-layer classifier.
- ``bert_onepass`` (one pass per sentence, as Wang et al. 2019's multiple-relations-at-once): the
  same encoder and markers, but every entity of the sentence marked ``@ * type * ... @`` at once,
  so the encoder runs once per sentence instead of once per pair; a pair's relation is scored from
  its head's and tail's marker states (their order gives the direction). Training sees every pair
  of each sentence, NONE included, for the cost of the sentence.
- ``features`` (a baseline): a logistic regression over hand-made features (the two types, their
  order, the distance, the words between, the words around).

Every classifier gives each pair's label and the probability it puts on it
(:meth:`NeuralRelations.confidences`): what ``build``'s calibrated threshold is set on.
"""

from __future__ import annotations

import json
import pickle
import random
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from kgad.extract.schema import ENTITY_TYPES, NONE, RELATION_LABELS, RELATIONS
from kgad.extract.training import Progress, best_of

Example = dict[str, Any]  #: a line of the relation JSONL (tokens, head, tail, relation)
MARKERS = ("</h>", "</t>", *(f"<h:{t}>" for t in ENTITY_TYPES), *(f"<t:{t}>" for t in ENTITY_TYPES))


def marked(example: Example) -> tuple[list[str], int, int, list[int], list[int]]:
    """The words with typed markers around the head and the tail, the positions of the head's and
    the tail's opening markers, and each word's distance to the head and to the tail."""
    head, tail = example["head"], example["tail"]
    words: list[str] = []
    at = {"h": 0, "t": 0}
    for i, token in enumerate(example["tokens"]):
        for side, span in (("h", head), ("t", tail)):
            if i == span["start"]:
                at[side] = len(words)
                words.append(f"<{side}:{span['type']}>")
        words.append(token.lower())
        for side, span in (("h", head), ("t", tail)):
            if i == span["end"] - 1:
                words.append(f"</{side}>")

    def distance(j: int, start: int, end: int) -> int:
        return 0 if start <= j <= end else (j - start if j < start else j - end)

    close = {s: next(j for j in range(at[s], len(words)) if words[j] == f"</{s}>") for s in ("h", "t")}
    to_head = [distance(j, at["h"], close["h"]) for j in range(len(words))]
    to_tail = [distance(j, at["t"], close["t"]) for j in range(len(words))]
    return words, at["h"], at["t"], to_head, to_tail


@dataclass
class RelationConfig:
    """How a relation classifier is built and trained (saved beside its weights)."""

    kind: str = "bilstm_att"  #: bilstm_att (the paper's) | bilstm | bert | bert_onepass | features
    epochs: int = 20
    batch: int = 32
    lr: float = 2e-3  #: the BiLSTMs' learning rate, and bert's classifier's
    encoder: str = "minilm"  #: bert*: minilm (the packaged weights) | tiny (random, tests)
    encoder_lr: float = 5e-5  #: bert*: the encoder's learning rate (linear warm-up over 10%, then decay to 0)
    word_dim: int = 100  #: word embedding size (randomly initialised, as the paper's)
    position_dim: int = 20
    max_distance: int = 30  #: positions beyond are clipped
    hidden: int = 128  #: LSTM units per direction
    relation_dim: int = 64  #: the relation embeddings r_k
    attention_dim: int = 128
    dropout: float = 0.3
    #: NONE pairs per relation pair in an epoch (a fresh sample each epoch; 0: all). A sentence
    #: of n entities makes n(n-1) pairs, most NONE; sampling them keeps an epoch short.
    none_ratio: float = 3.0
    seed: int = 0


class _Encoder(nn.Module):
    """Words and two position embeddings into a BiLSTM: the states h_i (eq. 8)."""

    def __init__(self, vocab: list[str], cfg: RelationConfig):
        super().__init__()
        self.cfg = cfg
        self.vocab = {w: i + 2 for i, w in enumerate(vocab)}  # 0 pad, 1 unknown
        self.words = nn.Embedding(len(vocab) + 2, cfg.word_dim, padding_idx=0)
        self.to_head = nn.Embedding(2 * cfg.max_distance + 1, cfg.position_dim)
        self.to_tail = nn.Embedding(2 * cfg.max_distance + 1, cfg.position_dim)
        self.lstm = nn.LSTM(cfg.word_dim + 2 * cfg.position_dim, cfg.hidden, batch_first=True, bidirectional=True)
        self.dropout = nn.Dropout(cfg.dropout)

    def forward(self, batch: list[Example]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        rows = [marked(e) for e in batch]
        width = max(len(r[0]) for r in rows)
        ids = torch.zeros(len(rows), width, dtype=torch.long)
        dh = torch.zeros(len(rows), width, dtype=torch.long)
        dt = torch.zeros(len(rows), width, dtype=torch.long)
        m = self.cfg.max_distance
        for b, (words, _, _, to_head, to_tail) in enumerate(rows):
            ids[b, : len(words)] = torch.tensor([self.vocab.get(w, 1) for w in words])
            dh[b, : len(words)] = torch.tensor([max(-m, min(m, d)) + m for d in to_head])
            dt[b, : len(words)] = torch.tensor([max(-m, min(m, d)) + m for d in to_tail])
        mask = ids != 0
        x = self.dropout(torch.cat([self.words(ids), self.to_head(dh), self.to_tail(dt)], dim=-1))
        h, _ = self.lstm(x)
        h = self.dropout(h)
        heads = torch.tensor([r[1] for r in rows])
        tails = torch.tensor([r[2] for r in rows])
        index = torch.arange(len(rows))
        return h, mask, h[index, heads], h[index, tails]


class AttentionGated(nn.Module):
    """The paper's relation extractor: BiLSTM, relation-based attention, relation gating."""

    def __init__(self, vocab: list[str], cfg: RelationConfig):
        super().__init__()
        self.cfg = cfg
        self.encoder = _Encoder(vocab, cfg)
        d = 2 * cfg.hidden
        k = len(RELATIONS)
        self.relations = nn.Parameter(torch.randn(k, cfg.relation_dim) * 0.1)  # r_k
        self.w_h = nn.Linear(d, cfg.attention_dim, bias=False)
        self.w_r = nn.Linear(cfg.relation_dim, cfg.attention_dim, bias=False)
        self.w_g = nn.Linear(d, cfg.attention_dim, bias=True)
        self.v = nn.Linear(cfg.attention_dim, 1, bias=False)
        self.gate = nn.Linear(2 * d, d)  # W_z, b_z (eq. 13)
        self.w_1 = nn.Linear(d, d)  # eq. 14
        self.w_2 = nn.Linear(d, d)
        self.score = nn.Sequential(nn.Linear(3 * d, d), nn.Tanh(), nn.Linear(d, 1))  # [h_head ; h_tail ; u_k]
        self.none = nn.Sequential(nn.Linear(3 * d, d), nn.Tanh(), nn.Linear(d, 1))  # [h_head ; h_tail ; s_g]

    def attention(self, h: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The sentence's global representation s_g (B, d) and each relation's weights over the
        words alpha (B, K, L), zero on padding (eqs. 9-11)."""
        weights = mask.unsqueeze(-1).float()
        s_g = (h * weights).sum(1) / weights.sum(1)
        e = self.v(torch.tanh(self.w_h(h).unsqueeze(1) + self.w_r(self.relations)[None, :, None, :]
                              + self.w_g(s_g)[:, None, None, :])).squeeze(-1)
        return s_g, torch.softmax(e.masked_fill(~mask.unsqueeze(1), float("-inf")), dim=-1)

    def forward(self, batch: list[Example]) -> torch.Tensor:
        h, mask, head, tail = self.encoder(batch)  # h: (B, L, d)
        s_g, alpha = self.attention(h, mask)
        s_k = torch.einsum("bkl,bld->bkd", alpha, h)  # eq. 12
        s_gk = s_g.unsqueeze(1).expand_as(s_k)
        g = torch.sigmoid(self.gate(torch.cat([s_gk, s_k], dim=-1)))  # eq. 13
        u = g * torch.tanh(self.w_1(s_gk)) + (1 - g) * torch.tanh(self.w_2(s_k))  # eq. 14
        k = u.shape[1]
        pair = torch.cat([head, tail], dim=-1)
        scores = self.score(torch.cat([pair.unsqueeze(1).expand(-1, k, -1), u], dim=-1)).squeeze(-1)  # eq. 15
        none = self.none(torch.cat([pair, s_g], dim=-1))
        return torch.cat([scores, none], dim=-1)  # (B, 9): RELATION_LABELS order


class PlainBiLstm(nn.Module):
    """The baseline: the same BiLSTM, no attention and no gating."""

    def __init__(self, vocab: list[str], cfg: RelationConfig):
        super().__init__()
        self.cfg = cfg
        self.encoder = _Encoder(vocab, cfg)
        d = 2 * cfg.hidden
        self.out = nn.Sequential(nn.Linear(3 * d, d), nn.Tanh(), nn.Linear(d, len(RELATION_LABELS)))

    def forward(self, batch: list[Example]) -> torch.Tensor:
        h, mask, head, tail = self.encoder(batch)
        pooled = h.masked_fill(~mask.unsqueeze(-1), float("-inf")).max(dim=1).values
        return self.out(torch.cat([head, tail, pooled], dim=-1))


def punct_marked(example: Example) -> tuple[list[str], int, int]:
    """The words with Zhou & Chen's typed entity markers in punctuation around the head
    (``@ * type * ... @``) and the tail (``# ^ type ^ ... #``), and where each opening marker is."""
    head, tail = example["head"], example["tail"]
    words: list[str] = []
    at = {"h": 0, "t": 0}
    for i, token in enumerate(example["tokens"]):
        for side, span, mark, star in (("h", head, "@", "*"), ("t", tail, "#", "^")):
            if i == span["start"]:
                at[side] = len(words)
                words += [mark, star, span["type"].lower(), star]
        words.append(token)
        for span, mark in ((head, "@"), (tail, "#")):
            if i == span["end"] - 1:
                words.append(mark)
    return words, at["h"], at["t"]


Span = tuple[int, int, str]  #: an entity of a pair: start, end (exclusive), type


def _span(side: dict[str, Any]) -> Span:
    return (int(side["start"]), int(side["end"]), str(side["type"]))


def all_marked(tokens: list[str], spans: list[Span]) -> tuple[list[str], dict[Span, int]]:
    """The words with every entity of ``spans`` marked ``@ * type * ... @`` (bert_onepass), and
    where each entity's opening marker is."""
    words: list[str] = []
    at: dict[Span, int] = {}
    for i, token in enumerate(tokens):
        for span in spans:
            if span[0] == i:
                at[span] = len(words)
                words += ["@", "*", span[2].lower(), "*"]
        words.append(token)
        words += ["@"] * sum(span[1] - 1 == i for span in spans)
    return words, at


def sentence_key(example: Example) -> tuple[str, ...]:
    return tuple(example["tokens"])


class MarkerBert(nn.Module):
    """BERT over the marked sentence (one pair, or with ``bert_onepass`` every entity of the
    sentence); the head's and the tail's opening markers' states, with their product, into a
    two-layer classifier of the 9 labels."""

    def __init__(self, tokenizer: Any, encoder: Any, cfg: RelationConfig):
        super().__init__()
        self.tokenizer, self.cfg = tokenizer, cfg
        self.encoder: Any = encoder  # a transformers BertModel
        h = encoder.config.hidden_size
        self.out = nn.Sequential(nn.Linear(3 * h, h), nn.ReLU(), nn.Dropout(cfg.dropout), nn.Linear(h, len(RELATION_LABELS)))

    @property
    def one_pass(self) -> bool:
        return self.cfg.kind == "bert_onepass"

    def forward(self, batch: list[Example]) -> torch.Tensor:
        """Logits (B, 9). With ``bert_onepass`` a sentence's entities are those of its pairs in
        ``batch``: pass a sentence's pairs together (:meth:`NeuralRelations.batches` does)."""
        from kgad.extract.encoder import word_pieces

        if self.one_pass:
            spans: dict[tuple[str, ...], set[Span]] = {}
            for e in batch:
                spans.setdefault(sentence_key(e), set()).update((_span(e["head"]), _span(e["tail"])))
            keys = list(spans)
            rows = [all_marked(list(k), sorted(spans[k])) for k in keys]
            row_of = {k: i for i, k in enumerate(keys)}
            words = [r[0] for r in rows]
            where = [(row_of[sentence_key(e)], rows[row_of[sentence_key(e)]][1][_span(e["head"])],
                      rows[row_of[sentence_key(e)]][1][_span(e["tail"])]) for e in batch]
        else:
            marked_rows = [punct_marked(e) for e in batch]
            words = [r[0] for r in marked_rows]
            where = [(b, r[1], r[2]) for b, r in enumerate(marked_rows)]
        pieces = word_pieces(self.tokenizer, words)
        hidden = self.encoder(**pieces.inputs).last_hidden_state  # (sentences, pieces, H)
        row = torch.tensor([w[0] for w in where])
        head = hidden[row, pieces.first[row, torch.tensor([w[1] for w in where])]]
        tail = hidden[row, pieces.first[row, torch.tensor([w[2] for w in where])]]
        return self.out(torch.cat([head, tail, head * tail], dim=-1))

    def parameter_groups(self) -> list[dict]:
        return [{"params": list(self.encoder.parameters()), "lr": self.cfg.encoder_lr},
                {"params": list(self.out.parameters()), "lr": self.cfg.lr}]


Net = AttentionGated | PlainBiLstm | MarkerBert


class NeuralRelations:
    """A neural relation classifier with its training loop."""

    def __init__(self, net: Net):
        self.net = net
        self.kind = net.cfg.kind

    @property
    def one_pass(self) -> bool:
        return isinstance(self.net, MarkerBert) and self.net.one_pass

    def batches(self, examples: list[Example], size: int) -> list[list[int]]:
        """Indices of ``examples`` in batches of ``size`` pairs, or with ``bert_onepass`` of
        ``size`` sentences, each sentence's pairs together in the order of first appearance."""
        if not self.one_pass:
            return [list(range(i, min(i + size, len(examples)))) for i in range(0, len(examples), size)]
        by: dict[tuple[str, ...], list[int]] = {}
        for i, e in enumerate(examples):
            by.setdefault(sentence_key(e), []).append(i)
        groups = list(by.values())
        return [[i for g in groups[k : k + size] for i in g] for k in range(0, len(groups), size)]

    @torch.no_grad()
    def confidences(self, examples: list[Example], batch: int = 64) -> list[tuple[str, float]]:
        """Each pair's label and the probability the classifier gives it."""
        self.net.eval()
        out: list[tuple[str, float] | None] = [None] * len(examples)
        for idx in self.batches(examples, batch if not self.one_pass else max(1, batch // 4)):
            p, j = torch.softmax(self.net([examples[i] for i in idx]), dim=-1).max(dim=-1)
            for i, k, q in zip(idx, j.tolist(), p.tolist(), strict=True):
                out[i] = (RELATION_LABELS[k], float(q))
        return [o for o in out if o is not None]

    def predict(self, examples: list[Example]) -> list[str]:
        return [label for label, _ in self.confidences(examples)]

    def steps(self, train: list[Example]) -> int:
        """The batches of a full training run (for the progress bar)."""
        cfg = self.net.cfg
        if self.one_pass:  # every pair, in batches of sentences
            return cfg.epochs * len(self.batches(train, cfg.batch))
        related = sum(e["relation"] != NONE for e in train)
        n = len(train) if cfg.none_ratio <= 0 else min(len(train), related + int(cfg.none_ratio * related))
        return cfg.epochs * ((n + cfg.batch - 1) // cfg.batch)

    def fit(self, train: list[Example], dev: list[Example], score: Any, progress: Progress) -> dict[str, Any]:
        cfg = self.net.cfg
        rng = random.Random(cfg.seed)
        torch.manual_seed(cfg.seed)
        labels = {r: i for i, r in enumerate(RELATION_LABELS)}
        if isinstance(self.net, MarkerBert):  # fine-tuning: AdamW, linear warm-up then decay
            optimizer: torch.optim.Optimizer = torch.optim.AdamW(self.net.parameter_groups(), weight_decay=0.01)
            steps, warm = self.steps(train), max(1, self.steps(train) // 10)
            schedule = torch.optim.lr_scheduler.LambdaLR(
                optimizer, lambda s: min((s + 1) / warm, max(0.0, (steps - s) / max(steps - warm, 1))))
        else:
            optimizer = torch.optim.Adam(self.net.parameters(), lr=cfg.lr)
            schedule = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: 1.0)

        related = [e for e in train if e["relation"] != NONE]
        unrelated = [e for e in train if e["relation"] == NONE]
        keep = len(unrelated) if cfg.none_ratio <= 0 else min(len(unrelated), int(cfg.none_ratio * len(related)))

        def parts() -> list[list[Example]]:
            """An epoch's batches: sampled NONE pairs beside every related one, shuffled; with
            bert_onepass whole sentences, shuffled, every pair of each."""
            if self.one_pass:
                groups = self.batches(train, 1)
                rng.shuffle(groups)
                return [[train[i] for g in groups[k : k + cfg.batch] for i in g] for k in range(0, len(groups), cfg.batch)]
            order = related + rng.sample(unrelated, keep)
            rng.shuffle(order)
            return [order[i : i + cfg.batch] for i in range(0, len(order), cfg.batch)]

        def epoch() -> float:
            self.net.train()
            total = 0.0
            for part in parts():
                gold = torch.tensor([labels[e["relation"]] for e in part])
                loss = nn.functional.cross_entropy(self.net(part), gold)
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(self.net.parameters(), 5.0)
                optimizer.step()
                schedule.step()
                total += loss.item()
                progress.step()
            return total

        return best_of(self.net, cfg.epochs, epoch, lambda: score(dev, self.predict(dev)), progress)

    def save(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        meta: dict[str, Any] = {"kind": self.kind, "config": asdict(self.net.cfg)}
        if isinstance(self.net, MarkerBert):
            self.net.encoder.save_pretrained(folder / "encoder")
            self.net.tokenizer.save_pretrained(folder / "encoder")
            state = {k: v for k, v in self.net.state_dict().items() if not k.startswith("encoder.")}
        else:
            meta["vocab"] = sorted(self.net.encoder.vocab, key=self.net.encoder.vocab.__getitem__)
            state = self.net.state_dict()
        (folder / "relations.json").write_text(json.dumps(meta, indent=1))
        torch.save(state, folder / "relations.pt")


def _features(example: Example) -> dict[str, float]:
    tokens = [t.lower() for t in example["tokens"]]
    head, tail = example["head"], example["tail"]
    first, second = (head, tail) if head["start"] < tail["start"] else (tail, head)
    between = tokens[first["end"] : second["start"]]
    gap = len(between)
    feats = {f"types={head['type']}>{tail['type']}": 1.0, f"head={head['type']}": 1.0, f"tail={tail['type']}": 1.0,
             f"order={'ht' if first is head else 'th'}": 1.0,
             f"gap={min(gap, 10) if gap < 10 else '10+'}": 1.0,
             f"headword={tokens[head['end'] - 1]}": 1.0, f"tailword={tokens[tail['end'] - 1]}": 1.0}
    for w in between:
        feats[f"between={w}"] = 1.0
    for a, b in zip(between, between[1:], strict=False):
        feats[f"between2={a}_{b}"] = 1.0
    if first["start"] > 0:
        feats[f"before={tokens[first['start'] - 1]}"] = 1.0
    if second["end"] < len(tokens):
        feats[f"after={tokens[second['end']]}"] = 1.0
    return feats


class FeatureRelations:
    """The feature baseline: a logistic regression (scikit-learn) over :func:`_features`."""

    kind = "features"

    def __init__(self, model: Any = None):
        self.model = model

    def fit(self, train: list[Example], dev: list[Example], score: Any, progress: Progress) -> dict[str, float]:
        from sklearn.feature_extraction import DictVectorizer
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline

        self.model = make_pipeline(DictVectorizer(), LogisticRegression(max_iter=2000, C=3.0))
        self.model.fit([_features(e) for e in train], [e["relation"] for e in train])
        progress.step()
        progress.close()
        return {"best_epoch": 1.0, "dev_f1": score(dev, self.predict(dev))}

    def confidences(self, examples: list[Example]) -> list[tuple[str, float]]:
        """Each pair's label and the regression's probability of it."""
        if not examples:
            return []
        proba = self.model.predict_proba([_features(e) for e in examples])
        classes = [str(c) for c in self.model.classes_]
        return [(classes[int(row.argmax())], float(row.max())) for row in proba]

    def predict(self, examples: list[Example]) -> list[str]:
        return [label for label, _ in self.confidences(examples)]

    def save(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "relations.json").write_text(json.dumps({"kind": self.kind}))
        (folder / "features.pkl").write_bytes(pickle.dumps(self.model))


def build(cfg: RelationConfig, train: list[Example]) -> NeuralRelations | FeatureRelations:
    """An untrained classifier of ``cfg.kind`` with its vocabulary from ``train``."""
    if cfg.kind == "features":
        return FeatureRelations()
    if cfg.kind in ("bert", "bert_onepass"):
        from kgad.extract.encoder import build_encoder

        tokenizer, encoder = build_encoder(cfg.encoder, seed=cfg.seed)
        torch.manual_seed(cfg.seed)
        return NeuralRelations(MarkerBert(tokenizer, encoder, cfg))
    torch.manual_seed(cfg.seed)
    vocab = sorted({w for e in train for w in marked(e)[0]} | set(MARKERS))
    nets: dict[str, type[AttentionGated] | type[PlainBiLstm]] = {"bilstm_att": AttentionGated, "bilstm": PlainBiLstm}
    if cfg.kind not in nets:
        raise SystemExit(f"kgad.extract: relation model {cfg.kind!r} is not allowed "
                         f"(allowed: bilstm_att, bilstm, bert, bert_onepass, features)")
    return NeuralRelations(nets[cfg.kind](vocab, cfg))


def load(folder: Path) -> NeuralRelations | FeatureRelations:
    """A classifier saved by ``save``; a folder that holds none is refused by name."""
    meta_file = folder / "relations.json"
    if not meta_file.is_file():
        raise SystemExit(f"kgad.extract: {folder} holds no trained relation classifier "
                         f"(run: python -m kgad.extract train)")
    meta = json.loads(meta_file.read_text())
    if meta["kind"] == "features":
        return FeatureRelations(pickle.loads((folder / "features.pkl").read_bytes()))  # noqa: S301 - our own file
    cfg = RelationConfig(**meta["config"])
    net: Net
    if cfg.kind in ("bert", "bert_onepass"):
        from kgad.extract.encoder import build_encoder

        net = MarkerBert(*build_encoder(cfg.encoder, folder=folder / "encoder"), cfg)
        missing, unexpected = net.load_state_dict(torch.load(folder / "relations.pt", weights_only=True), strict=False)
        if unexpected or any(not k.startswith("encoder.") for k in missing):
            raise SystemExit(f"kgad.extract: {folder / 'relations.pt'} does not fit its classifier ({missing or unexpected})")
    else:
        net = (AttentionGated if cfg.kind == "bilstm_att" else PlainBiLstm)(meta["vocab"], cfg)
        net.load_state_dict(torch.load(folder / "relations.pt", weights_only=True))
    net.eval()
    return NeuralRelations(net)


def none_rate(examples: list[Example]) -> float:
    """The share of NONE pairs (what always predicting NONE gets right, with F1 0)."""
    return sum(e["relation"] == NONE for e in examples) / max(len(examples), 1)
