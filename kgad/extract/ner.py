"""Entity taggers over IOB2 tags: the paper's BERT + CRF, and two baselines.

BERT + linear + CRF (the paper's, its eqs. 6-7), and the baselines a reviewer asks for: a
BiLSTM-CRF without BERT (word and character embeddings learnt from our corpus) and a dictionary
(gazetteer) tagger of the training split's entity strings.

Every tagger has ``predict(sentences) -> tags`` and ``save(folder)``; :func:`load` reads any.
"""

from __future__ import annotations

import json
import random
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from kgad.extract.schema import OUTSIDE, TAGS
from kgad.extract.training import Progress, best_of

Sentences = list[list[str]]
Tagged = list[tuple[list[str], list[str]]]


def _crf(num_tags: int) -> nn.Module:
    from torchcrf import CRF

    return CRF(num_tags, batch_first=True)


def spans_of(tags: list[str]) -> list[tuple[int, int, str]]:
    """The (start, end exclusive, type) entity spans of an IOB2 tag sequence (strict: an I- that
    does not continue a span of its type starts none)."""
    out: list[tuple[int, int, str]] = []
    start: int | None = None
    kind = ""
    for i, tag in enumerate([*tags, OUTSIDE]):
        if start is not None and (tag == OUTSIDE or tag.startswith("B-") or tag[2:] != kind):
            out.append((start, i, kind))
            start, kind = None, ""
        if tag.startswith("B-"):
            start, kind = i, tag[2:]
    return out


# ---------------------------------------------------------------- dictionary baseline


class GazetteerTagger:
    """Longest match, left to right, of the training split's entity strings (lower-cased), each
    with the type it was annotated with most often."""

    kind = "gazetteer"

    def __init__(self, entries: dict[tuple[str, ...], str]):
        self.entries = entries
        self.longest = max((len(k) for k in entries), default=0)

    @classmethod
    def fit(cls, train: Tagged) -> GazetteerTagger:
        seen: dict[tuple[str, ...], Counter] = {}
        for tokens, tags in train:
            for start, end, kind in spans_of(tags):
                seen.setdefault(tuple(t.lower() for t in tokens[start:end]), Counter())[kind] += 1
        return cls({k: c.most_common(1)[0][0] for k, c in seen.items()})

    def predict(self, sentences: Sentences) -> list[list[str]]:
        out = []
        for tokens in sentences:
            low = [t.lower() for t in tokens]
            tags, i = [OUTSIDE] * len(tokens), 0
            while i < len(tokens):
                for n in range(min(self.longest, len(tokens) - i), 0, -1):
                    kind = self.entries.get(tuple(low[i : i + n]))
                    if kind:
                        tags[i : i + n] = [f"B-{kind}"] + [f"I-{kind}"] * (n - 1)
                        i += n
                        break
                else:
                    i += 1
            out.append(tags)
        return out

    def save(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "gazetteer.json").write_text(json.dumps(
            {"kind": self.kind, "entries": [[list(k), v] for k, v in sorted(self.entries.items())]}, indent=0))


# ---------------------------------------------------------------- neural taggers


@dataclass
class TaggerConfig:
    """How a neural tagger is built and trained (saved beside its weights)."""

    kind: str = "bert_crf"  #: bert_crf | bilstm_crf
    encoder: str = "minilm"  #: bert_crf: minilm (packaged weights) | tiny (random, tests)
    epochs: int = 12
    batch: int = 16
    lr: float = 5e-5  #: the encoder's learning rate (bert_crf); the BiLSTM's is head_lr
    head_lr: float = 5e-3  #: the linear layer's and the CRF's (and the whole BiLSTM-CRF's)
    dropout: float = 0.1
    word_dim: int = 100  #: bilstm_crf: word embedding size
    char_dim: int = 30  #: bilstm_crf: character embedding size (a CNN over each word's characters)
    hidden: int = 128  #: bilstm_crf: LSTM units per direction
    seed: int = 0


class BertCrf(nn.Module):
    """BERT, a word's first piece, dropout, a linear map to the tag scores (eq. 6), a CRF (eq. 7)."""

    def __init__(self, tokenizer: Any, encoder: Any, cfg: TaggerConfig):
        super().__init__()
        self.tokenizer, self.cfg = tokenizer, cfg
        self.encoder: Any = encoder  # a transformers BertModel
        self.dropout = nn.Dropout(cfg.dropout)
        self.linear = nn.Linear(encoder.config.hidden_size, len(TAGS))
        self.crf: Any = _crf(len(TAGS))

    def emissions(self, sentences: Sentences) -> tuple[torch.Tensor, torch.Tensor]:
        from kgad.extract.encoder import word_pieces

        pieces = word_pieces(self.tokenizer, sentences)
        hidden = self.encoder(**pieces.inputs).last_hidden_state  # (batch, pieces, H)
        words = torch.gather(hidden, 1, pieces.first.unsqueeze(-1).expand(-1, -1, hidden.shape[-1]))
        return self.linear(self.dropout(words)), pieces.mask

    def parameter_groups(self) -> list[dict]:
        head = [*self.linear.parameters(), *self.crf.parameters()]
        return [{"params": list(self.encoder.parameters()), "lr": self.cfg.lr},
                {"params": head, "lr": self.cfg.head_lr}]


class BiLstmCrf(nn.Module):
    """Word embeddings and a character CNN, a BiLSTM, a linear map to tag scores, a CRF."""

    def __init__(self, words: list[str], chars: list[str], cfg: TaggerConfig):
        super().__init__()
        self.cfg = cfg
        self.words = {w: i + 2 for i, w in enumerate(words)}  # 0 pad, 1 unknown
        self.chars = {c: i + 2 for i, c in enumerate(chars)}
        self.word_emb = nn.Embedding(len(words) + 2, cfg.word_dim, padding_idx=0)
        self.char_emb = nn.Embedding(len(chars) + 2, cfg.char_dim, padding_idx=0)
        self.char_cnn = nn.Conv1d(cfg.char_dim, cfg.char_dim, kernel_size=3, padding=1)
        self.lstm = nn.LSTM(cfg.word_dim + cfg.char_dim, cfg.hidden, batch_first=True, bidirectional=True)
        self.dropout = nn.Dropout(max(cfg.dropout, 0.3))
        self.linear = nn.Linear(2 * cfg.hidden, len(TAGS))
        self.crf: Any = _crf(len(TAGS))

    def emissions(self, sentences: Sentences) -> tuple[torch.Tensor, torch.Tensor]:
        width = max(len(s) for s in sentences)
        longest = max(len(t) for s in sentences for t in s)
        ids = torch.zeros(len(sentences), width, dtype=torch.long)
        chars = torch.zeros(len(sentences), width, longest, dtype=torch.long)
        for b, tokens in enumerate(sentences):
            for i, token in enumerate(tokens):
                ids[b, i] = self.words.get(token.lower(), 1)
                for j, c in enumerate(token):
                    chars[b, i, j] = self.chars.get(c, 1)
        mask = ids != 0
        c = self.char_emb(chars.view(-1, longest)).transpose(1, 2)  # (B*W, C, L)
        c = self.char_cnn(c).max(dim=2).values.view(len(sentences), width, -1)
        x = self.dropout(torch.cat([self.word_emb(ids), c], dim=-1))
        out, _ = self.lstm(x)
        return self.linear(self.dropout(out)), mask

    def parameter_groups(self) -> list[dict]:
        return [{"params": list(self.parameters()), "lr": self.cfg.head_lr}]


class NeuralTagger:
    """A BertCrf or BiLstmCrf network with its training loop and decoding."""

    def __init__(self, net: BertCrf | BiLstmCrf):
        self.net = net
        self.kind = net.cfg.kind

    def _tag_ids(self, tags: list[list[str]], width: int) -> torch.Tensor:
        index = {t: i for i, t in enumerate(TAGS)}
        out = torch.zeros(len(tags), width, dtype=torch.long)
        for b, seq in enumerate(tags):
            out[b, : len(seq)] = torch.tensor([index[t] for t in seq])
        return out

    def loss(self, batch: Tagged) -> torch.Tensor:
        emissions, mask = self.net.emissions([t for t, _ in batch])
        gold = self._tag_ids([g for _, g in batch], emissions.shape[1])
        # pytorch-crf needs the first timestep unmasked: every sentence has a first word
        assert bool(mask[:, 0].all()), "a sentence without words"
        return -self.net.crf(emissions, gold, mask=mask, reduction="mean")

    @torch.no_grad()
    def predict(self, sentences: Sentences, batch: int = 32) -> list[list[str]]:
        self.net.eval()
        out: list[list[str]] = []
        for i in range(0, len(sentences), batch):
            part = sentences[i : i + batch]
            emissions, mask = self.net.emissions(part)
            out.extend([TAGS[j] for j in seq] for seq in self.net.crf.decode(emissions, mask=mask))
        return out

    def fit(self, train: Tagged, dev: Tagged, score: Any, progress: Progress) -> dict[str, Any]:
        """Train for ``cfg.epochs``, keeping the weights of the epoch with the best dev score."""
        cfg = self.net.cfg
        rng = random.Random(cfg.seed)
        torch.manual_seed(cfg.seed)
        optimizer = torch.optim.AdamW(self.net.parameter_groups(), weight_decay=0.01)
        steps = cfg.epochs * ((len(train) + cfg.batch - 1) // cfg.batch)
        schedule = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: max(0.0, 1 - s / max(steps, 1)))

        def epoch() -> float:
            self.net.train()
            order = list(train)
            rng.shuffle(order)
            total = 0.0
            for i in range(0, len(order), cfg.batch):
                loss = self.loss(order[i : i + cfg.batch])
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(self.net.parameters(), 5.0)
                optimizer.step()
                schedule.step()
                total += loss.item()
                progress.step()
            return total

        return best_of(self.net, cfg.epochs, epoch, lambda: score(dev, self.predict([t for t, _ in dev])), progress)

    def save(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        meta: dict[str, Any] = {"kind": self.kind, "config": asdict(self.net.cfg)}
        if isinstance(self.net, BertCrf):
            self.net.encoder.save_pretrained(folder / "encoder")
            self.net.tokenizer.save_pretrained(folder / "encoder")
            state = {k: v for k, v in self.net.state_dict().items() if not k.startswith("encoder.")}
        else:
            meta["words"] = sorted(self.net.words, key=self.net.words.__getitem__)
            meta["chars"] = sorted(self.net.chars, key=self.net.chars.__getitem__)
            state = self.net.state_dict()
        torch.save(state, folder / "head.pt")
        (folder / "tagger.json").write_text(json.dumps(meta, indent=1))


def bert_crf(cfg: TaggerConfig) -> NeuralTagger:
    from kgad.extract.encoder import build_encoder

    tokenizer, encoder = build_encoder(cfg.encoder, seed=cfg.seed)
    torch.manual_seed(cfg.seed)
    return NeuralTagger(BertCrf(tokenizer, encoder, cfg))


def bilstm_crf(cfg: TaggerConfig, train: Tagged) -> NeuralTagger:
    torch.manual_seed(cfg.seed)
    words = sorted({t.lower() for tokens, _ in train for t in tokens})
    chars = sorted({c for tokens, _ in train for t in tokens for c in t})
    return NeuralTagger(BiLstmCrf(words, chars, cfg))


def load(folder: Path) -> GazetteerTagger | NeuralTagger:
    """A tagger saved by ``save``; a folder that holds none is refused by name."""
    if (folder / "gazetteer.json").is_file():
        data = json.loads((folder / "gazetteer.json").read_text())
        return GazetteerTagger({tuple(k): v for k, v in data["entries"]})
    if not (folder / "tagger.json").is_file():
        raise SystemExit(f"kgad.extract: {folder} holds no trained tagger (run: python -m kgad.extract train)")
    meta = json.loads((folder / "tagger.json").read_text())
    cfg = TaggerConfig(**meta["config"])
    if meta["kind"] == "bert_crf":
        from kgad.extract.encoder import build_encoder

        tokenizer, encoder = build_encoder(cfg.encoder, folder=folder / "encoder")
        net: BertCrf | BiLstmCrf = BertCrf(tokenizer, encoder, cfg)
    else:
        net = BiLstmCrf(meta["words"], meta["chars"], cfg)
    missing, unexpected = net.load_state_dict(torch.load(folder / "head.pt", weights_only=True), strict=False)
    if unexpected or any(not k.startswith("encoder.") for k in missing):
        raise SystemExit(f"kgad.extract: {folder / 'head.pt'} does not fit its tagger ({missing or unexpected})")
    net.eval()
    return NeuralTagger(net)
