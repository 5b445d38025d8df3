"""Training the sentence reader (:mod:`streamer.meaning.reader`): ``kansei train``.

Data: the GoEmotions train split mapped to Ekman's six emotions + neutral (a directory with
``train.tsv``, ``dev.tsv`` and ``labels.txt``, as in GoEmotions' ``data/ekman``; plain or
``.gz``) and the chat lines written for Kansei Face (the :data:`CHAT_TRAIN` files in the
package's ``data``, ``label<TAB>text``). A comment with several labels counts once per
label, each with weight ``1 / labels``; a chat line counts :data:`CHAT_WEIGHT` times.

The model: :func:`~streamer.meaning.reader.line_features` hashed counts, sublinear TF-IDF
(smoothed IDF of the training lines), L2-normalised, then a multinomial logistic regression
(:func:`fit_softmax`: L-BFGS from scipy for a fixed number of iterations from a fixed start,
fixed ``C``, no randomness), its logits scaled by :data:`SHARPNESS`; the long-line reader
(:data:`~streamer.meaning.reader.LONG_WORDS`) is the same fit over the same features on the
GoEmotions comments alone (``Example.comment``). Everything is ordered
and deterministic, and the arrays are written to a zip with fixed timestamps, so the same
data gives the same file, byte for byte on the same platform (the tests rebuild the shipped
one). Training needs numpy and scipy only, as the run time does.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import math
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from streamer.errors import ConfigError
from streamer.meaning.reader import (
    BUCKETS,
    NEUTRAL,
    READER_LABELS,
    SentenceReader,
    line_features,
)
from streamer.meaning.sentences import f1_scores
from streamer.vocab import canonical_emotion

__all__ = [
    "CHAT_TRAIN",
    "CHAT_WEIGHT",
    "SHARPNESS",
    "C",
    "Example",
    "arrays_digest",
    "fit_softmax",
    "read_goemotions",
    "read_labelled",
    "reader_f1",
    "train_arrays",
    "write_arrays",
]

#: Inverse regularisation strength of the logistic regression (tuned on GoEmotions dev).
C: Final = 4.0
#: How many GoEmotions comments one chat line written for Kansei Face counts as.
CHAT_WEIGHT: Final = 3.0
#: Class weights are ``(n / (7 n_class)) ** CLASS_BALANCE``: 0 none, 1 fully balanced.
CLASS_BALANCE: Final = 0.5
#: L-BFGS iterations (the dev figures stop moving by then: docs/model-card.md).
MAX_ITER: Final = 150
#: The fitted logits are multiplied by this (temperature scaling, the inverse of a softmax
#: temperature): with sharper probabilities the fusion shows more of the lines the reader is
#: sure of, within the dev sets' calm limits, than any setting of its constants alone (chosen
#: with them: docs/model-card.md, step 8). The top class, and so the reader alone's figures,
#: are unchanged.
SHARPNESS: Final = 1.3
#: The chat line files the reader learns from (streamer/meaning/data), in this order.
CHAT_TRAIN: Final = ("reader_chat_train.tsv", "reader_chat_styles_train.tsv",
                      "reader_chat_situations_train.tsv", "reader_chat_ja_train.tsv",
                      "reader_chat_calm_train.tsv", "reader_chat_variety_train.tsv",
                      "reader_chat_breadth_train.tsv")
_FIXED_TIME: Final = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True, slots=True)
class Example:
    text: str
    label: str  # one of READER_LABELS
    weight: float = 1.0
    #: a GoEmotions comment: the long-line reader is fitted on these alone
    comment: bool = False


def _label(name: str) -> str | None:
    name = name.strip().lower()
    return NEUTRAL if name == NEUTRAL else canonical_emotion(name)


def _open_text(path: Path) -> str:
    for candidate in (path, path.with_name(path.name + ".gz")):
        if candidate.is_file():
            raw = candidate.read_bytes()
            if candidate.suffix == ".gz":
                raw = gzip.decompress(raw)
            return raw.decode("utf-8")
    raise ConfigError(f"{path} not found; give --goemotions the folder with "
                      "GoEmotions' Ekman train.tsv, dev.tsv and labels.txt")


def read_goemotions(folder: Path, split: str, single_only: bool = False) -> list[Example]:
    """``split`` (``train`` or ``dev``) of a GoEmotions Ekman folder as examples."""
    if split not in ("train", "dev"):
        raise ConfigError("the reader is trained and tuned on train and dev only")
    names = [_label(n) for n in _open_text(folder / "labels.txt").split()]
    if None in names:
        raise ConfigError(f"{folder / 'labels.txt'} names a class that is not an "
                          f"Ekman emotion or neutral: {names}")
    return parse_goemotions(_open_text(folder / f"{split}.tsv"), names, single_only)


def parse_goemotions(text: str, names: Sequence[str | None], single_only: bool = False,
                     ) -> list[Example]:
    out: list[Example] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.split("\t")
        if len(fields) < 2:
            raise ConfigError(f"GoEmotions line {number}: expected "
                              "'text<TAB>label ids<TAB>id'")
        try:
            ids = sorted({int(i) for i in fields[1].split(",")})
            labels = [names[i] for i in ids]
        except (ValueError, IndexError) as exc:
            raise ConfigError(f"GoEmotions line {number}: bad label ids "
                              f"{fields[1]!r}") from exc
        if single_only and len(labels) != 1:
            continue
        for label in labels:
            assert label is not None
            out.append(Example(fields[0], label, 1.0 / len(labels), comment=True))
    return out


def read_labelled(text: str, weight: float = 1.0) -> list[Example]:
    """``label<TAB>text`` lines (``#`` comments) as examples."""
    out: list[Example] = []
    for line in text.splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        head, _, body = line.partition("\t")
        label = _label(head)
        if label is None or not body.strip():
            raise ConfigError(f"bad labelled line {line!r}")
        out.append(Example(body.strip(), label, weight))
    return out


def chat_train() -> list[Example]:
    data = resources.files("streamer.meaning.data")
    return [example for name in CHAT_TRAIN
            for example in read_labelled(data.joinpath(name).read_text("utf-8"), CHAT_WEIGHT)]


def _matrix(texts: Iterable[str]) -> Any:
    from scipy.sparse import csr_matrix

    indptr = [0]
    indices: list[int] = []
    data: list[float] = []
    for text in texts:
        counts = line_features(text)
        for bucket in sorted(counts):
            indices.append(bucket)
            data.append(1.0 + math.log(counts[bucket]))
        indptr.append(len(indices))
    return csr_matrix((np.asarray(data), np.asarray(indices, dtype=np.int64),
                       np.asarray(indptr, dtype=np.int64)), shape=(len(indptr) - 1, BUCKETS))


def _normalise_rows(matrix: Any) -> Any:
    squares = np.asarray(matrix.multiply(matrix).sum(axis=1)).ravel()
    norms = np.sqrt(squares)
    norms[norms == 0] = 1.0
    from scipy.sparse import diags

    return diags(1.0 / norms) @ matrix


def train_arrays(examples: Sequence[Example], c: float = C,
                 progress: Callable[[str], None] = lambda _: None,
                 max_iter: int = MAX_ITER, sharpness: float = SHARPNESS,
                 ) -> dict[str, npt.NDArray[Any]]:
    """The reader's arrays (``weights`` float16, ``bias`` float32, ``idf`` float16), the fitted
    logits scaled by ``sharpness``; with comments among the examples, and other lines too, also
    the long-line reader's (``long_weights``, ``long_bias``: the same fit on the comments
    alone, over the same features and IDF)."""
    from scipy.sparse import csr_matrix

    progress(f"features of {len(examples):,} examples")
    tf = _matrix(e.text for e in examples)
    df = np.bincount(tf.indices, minlength=BUCKETS)
    idf64 = np.where(df > 0, np.log((1 + len(examples)) / (1 + df)) + 1.0, 0.0)
    idf = idf64.astype(np.float16)
    x = _normalise_rows(tf @ _diag(idf.astype(np.float64)))
    active = np.flatnonzero(df)  # a bucket no line has keeps a zero weight
    x = csr_matrix(x)[:, active].astype(np.float32)
    y = np.asarray([READER_LABELS.index(e.label) for e in examples])
    weight = np.asarray([e.weight for e in examples])

    def fit(rows: npt.NDArray[np.int64], name: str) -> tuple[npt.NDArray[np.float16],
                                                             npt.NDArray[np.float32]]:
        part = x[rows]
        totals = np.bincount(y[rows], weights=weight[rows], minlength=len(READER_LABELS))
        balance = (totals.sum() / (len(READER_LABELS) * np.maximum(totals, 1e-9))
                   ) ** CLASS_BALANCE
        progress(f"{name}: logistic regression (C={c}, {part.nnz:,} non-zeros, "
                 f"{max_iter} iterations)")
        coef, intercept = fit_softmax(part, y[rows], weight[rows] * balance[y[rows]], c,
                                      max_iter)
        weights = np.zeros((BUCKETS, len(READER_LABELS)), np.float16)
        weights[active] = (sharpness * coef).astype(np.float16)
        return weights, (sharpness * intercept).astype(np.float32)

    weights, bias = fit(np.arange(len(examples)), "the reader")
    out: dict[str, npt.NDArray[Any]] = {"weights": weights, "bias": bias, "idf": idf}
    comments = np.flatnonzero([e.comment for e in examples])
    if 0 < comments.size < len(examples):
        out["long_weights"], out["long_bias"] = fit(comments, "the long-line reader")
    return out


def fit_softmax(x: Any, y: npt.NDArray[np.int64], sample_weight: npt.NDArray[np.float64],
                c: float, max_iter: int) -> tuple[npt.NDArray[np.float64],
                                                  npt.NDArray[np.float64]]:
    """Multinomial logistic regression: minimise ``sum_i w_i CE_i + |W|^2 / 2c`` (biases not
    penalised; divided by ``sum w`` for scale) by L-BFGS (scipy) for ``max_iter`` iterations
    from zero weights and the weighted log class priors as biases. The products with the
    sparse ``x`` are float32 (half the memory traffic of float64: the bulk of the time)."""
    from scipy.optimize import minimize

    k = len(READER_LABELS)
    n, features = x.shape
    xt = x.T.tocsr()
    share = sample_weight / sample_weight.sum()
    reg = 1.0 / (c * sample_weight.sum())
    rows = np.arange(n)
    onehot = np.zeros((n, k))
    onehot[rows, y] = 1.0

    def loss_and_gradient(theta: npt.NDArray[np.float64]) -> tuple[
            float, npt.NDArray[np.float64]]:
        w = theta[: features * k].reshape(features, k)
        z = np.asarray(x @ w.astype(np.float32), dtype=np.float64) + theta[features * k:]
        z -= z.max(axis=1, keepdims=True)
        e = np.exp(z)
        total = e.sum(axis=1)
        loss = float(share @ (np.log(total) - z[rows, y])) + 0.5 * reg * float(
            np.sum(w * w))
        g = (e / total[:, None] - onehot) * share[:, None]
        gw = np.asarray(xt @ g.astype(np.float32), dtype=np.float64) + reg * w
        return loss, np.concatenate([gw.ravel(), g.sum(axis=0)])

    prior = np.log(np.maximum(np.bincount(y, weights=share, minlength=k), 1e-12))
    start = np.concatenate([np.zeros(features * k), prior - prior.mean()])
    result = minimize(loss_and_gradient, start, jac=True, method="L-BFGS-B",
                      options={"maxiter": max_iter, "gtol": 0.0, "ftol": 0.0})
    theta = result.x
    return theta[: features * k].reshape(features, k), theta[features * k:]


def _diag(values: npt.NDArray[np.float64]) -> Any:
    from scipy.sparse import diags

    return diags(values)


def arrays_digest(arrays: Mapping[str, npt.NDArray[Any]]) -> str:
    """SHA-256 over the arrays' names, dtypes, shapes and bytes, in name order."""
    digest = hashlib.sha256()
    for name in sorted(arrays):
        array = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}:{array.dtype.str}:{array.shape};".encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def write_arrays(path: Path, arrays: Mapping[str, npt.NDArray[Any]]) -> None:
    """An ``.npz`` numpy reads, with fixed timestamps and order (same arrays, same bytes)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name in sorted(arrays):
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(arrays[name]),
                                      allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_FIXED_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, member.getvalue(), compresslevel=9)
    path.write_bytes(buffer.getvalue())


def reader_f1(reader: SentenceReader, examples: Sequence[Example]) -> dict[str, float]:
    """The reader alone (its top class) on labelled examples."""
    f1 = f1_scores([e.label for e in examples], [reader.read(e.text).top for e in examples])
    return {**f1, "macro": sum(f1.values()) / len(f1)}
