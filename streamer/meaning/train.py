"""Training the sentence reader (:mod:`streamer.meaning.reader`): ``kansei train``.

Data: the GoEmotions train split mapped to Ekman's six emotions + neutral (a directory with
``train.tsv``, ``dev.tsv`` and ``labels.txt``, as in GoEmotions' ``data/ekman``; plain or
``.gz``) and the chat lines written for Kansei Face (the :data:`CHAT_TRAIN` files in the
package's ``data``, ``label<TAB>text``). A comment with several labels counts once per
label, each with weight ``1 / labels``; a chat line counts :data:`CHAT_WEIGHT` times.

The model: :func:`~streamer.meaning.reader.line_features` hashed counts, sublinear TF-IDF
(smoothed IDF of the training lines), L2-normalised, then a multinomial logistic regression
(:func:`fit_softmax`: L-BFGS scaled by the Hessian's diagonal, for a fixed number of
iterations from a fixed start, fixed ``C``, no randomness, no sum through BLAS), its logits
scaled by :data:`SHARPNESS`; the long-line reader is the same fit over the same features on
the GoEmotions comments alone (``Example.comment``), and the comment gate that decides which
lines it reads a two-class logistic regression of the comments against the chat lines over
the same features and :data:`~streamer.meaning.reader.GATE_FEATURES` (:func:`_fit_gate`).
Everything is ordered and deterministic, and the arrays are written to a zip with fixed
timestamps, so the same data gives the same file, byte for byte on x86-64 with numpy's
kernels held to AVX2 (:mod:`streamer.meaning.kernels`; the tests rebuild the shipped one).
Training needs numpy and scipy only, as the run time does.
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
    comment_features,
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
#: L-BFGS iterations: the fit is within 0.1 % of its optimum by then, so the figures do not
#: depend on the path it took (docs/model-card.md, step 11).
MAX_ITER: Final = 100
#: The fitted logits are multiplied by this (temperature scaling, the inverse of a softmax
#: temperature): with sharper probabilities the fusion shows more of the lines the reader is
#: sure of, within the dev sets' calm limits, than any setting of its constants alone (chosen
#: with them: docs/model-card.md, step 8; measured again for the converged fit, step 11). The
#: top class, and so the reader alone's figures, are unchanged.
SHARPNESS: Final = 1.3
#: The comment gate's inverse regularisation strength (a two-class softmax's: a binary
#: logistic regression's at twice this) and its L-BFGS iterations.
GATE_C: Final = 0.5
GATE_ITER: Final = 30
#: Naive-Bayes scaling of the weights' prior (:func:`nb_scale`): the count smoothing and the
#: power of the log-count ratio (tuned on GoEmotions dev: docs/model-card.md, step 19).
NB_SMOOTHING: Final = 1.0
NB_POWER: Final = 0.5
#: The chat line files the reader learns from (streamer/meaning/data), in this order.
CHAT_TRAIN: Final = ("reader_chat_train.tsv", "reader_chat_styles_train.tsv",
                      "reader_chat_situations_train.tsv", "reader_chat_ja_train.tsv",
                      "reader_chat_calm_train.tsv", "reader_chat_variety_train.tsv",
                      "reader_chat_breadth_train.tsv", "reader_chat_range_train.tsv",
                      "reader_chat_reach_train.tsv", "reader_chat_voices_train.tsv",
                      "reader_chat_scenes_train.tsv", "reader_chat_ja_scenes_train.tsv")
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
    # sublinear TF (1 + ln count) of each line's buckets, each row's buckets in ascending order
    from scipy.sparse import csr_matrix

    lengths: list[int] = []
    buckets: list[int] = []
    counts: list[int] = []
    for text in texts:
        features = line_features(text)
        lengths.append(len(features))
        buckets.extend(features)
        counts.extend(features.values())
    index = np.asarray(buckets, dtype=np.int64)
    count = np.asarray(counts, dtype=np.int64)
    indptr = np.zeros(len(lengths) + 1, dtype=np.int64)
    np.cumsum(lengths, out=indptr[1:])
    # math.log over the few counts there are: the values a loop over the lines gives
    most = int(count.max(initial=0))
    sublinear = np.asarray([0.0] + [1.0 + math.log(c) for c in range(1, most + 1)])
    matrix = csr_matrix((sublinear[count], index, indptr), shape=(len(lengths), BUCKETS))
    matrix.sort_indices()  # row by row in C++: a third of the time a lexsort of them all took
    return matrix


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
    alone, over the same features and IDF) and the comment gate (``gate_weights`` float16 over
    the same features, ``comment_gate`` float64: :func:`_fit_gate`)."""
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
                                      max_iter, scale=nb_scale(part, y[rows], weight[rows]))
        weights = np.zeros((BUCKETS, len(READER_LABELS)), np.float16)
        weights[active] = (sharpness * coef).astype(np.float16)
        return weights, (sharpness * intercept).astype(np.float32)

    weights, bias = fit(np.arange(len(examples)), "the reader")
    out: dict[str, npt.NDArray[Any]] = {"weights": weights, "bias": bias, "idf": idf}
    comments = np.flatnonzero([e.comment for e in examples])
    if 0 < comments.size < len(examples):
        out["long_weights"], out["long_bias"] = fit(comments, "the long-line reader")
        out["gate_weights"], out["comment_gate"] = _fit_gate(
            examples, x, active, idf.astype(np.float64), weight, progress)
    return out


def nb_scale(x: Any, y: npt.NDArray[np.int64], weight: npt.NDArray[np.float64],
             classes: int = len(READER_LABELS)) -> npt.NDArray[np.float64]:
    """Each weight's scale in :func:`fit_softmax` (features x classes): ``|r| ** NB_POWER`` of
    the feature's naive-Bayes log-count ratio for the class, ``r = log(p_in / p_out)``, where
    ``p_in`` is ``a +`` the weighted count of the class's lines that have the feature, over
    its sum across the features, ``p_out`` the same for the other classes' lines, and ``a``
    :data:`NB_SMOOTHING` (NB-SVM, Wang and Manning 2012, as a prior on the weights). A feature
    that tells a class apart may take a large weight for it; one as common in and out of it
    is held near zero."""
    present = x.copy()
    present.data[:] = 1.0
    onehot = np.zeros((x.shape[0], classes))
    onehot[np.arange(x.shape[0]), y] = weight
    counts = np.asarray(present.T.astype(np.float64) @ onehot)
    inside = counts + NB_SMOOTHING
    outside = counts.sum(axis=1, keepdims=True) - counts + NB_SMOOTHING
    ratio: npt.NDArray[np.float64] = (np.log(inside / inside.sum(axis=0))
                                      - np.log(outside / outside.sum(axis=0)))
    return np.power(np.abs(ratio), NB_POWER)


def _closed(text: str) -> str:
    # a chat line written as a sentence: a full stop last (the capital a phone adds first is
    # folded away by the features anyway)
    text = text.rstrip()
    return text if text[-1:] in (".", "?", "!") else text + "."


def _fit_gate(examples: Sequence[Example], x: Any, active: npt.NDArray[np.int64],
              idf: npt.NDArray[np.float64], weight: npt.NDArray[np.float64],
              progress: Callable[[str], None]) -> tuple[npt.NDArray[np.float16],
                                                       npt.NDArray[np.float64]]:
    """The comment gate: a two-class :func:`fit_softmax` of the comments against the other
    lines over the hashed features and the standardised
    :data:`~streamer.meaning.reader.GATE_FEATURES`, each side half the weight. A chat line
    counts half as written and half closed by a full stop (:func:`_closed`): most chat
    training lines are written without one and most comments with, and a chat line typed as
    a sentence is still chat."""
    from scipy.sparse import csr_matrix, hstack, vstack

    closed = {i: _closed(e.text) for i, e in enumerate(examples) if not e.comment}
    changed = np.asarray([i for i, text in closed.items() if text != examples[i].text],
                         dtype=np.int64)
    extra = _normalise_rows(_matrix(closed[i] for i in changed) @ _diag(idf))
    rows = vstack([x, csr_matrix(extra)[:, active].astype(np.float32)]).tocsr()
    texts = [e.text for e in examples] + [closed[i] for i in changed]
    side = np.asarray([e.comment for e in examples], dtype=np.int64)
    y = np.concatenate([side, side[changed]])
    w = np.concatenate([weight, weight[changed] / 2.0])
    w[changed] /= 2.0
    w /= np.bincount(y, weights=w, minlength=2)[y]
    w *= len(w) / w.sum()  # fit_softmax's regularisation is per unit of weight
    dense = np.asarray([comment_features(t) for t in texts], dtype=np.float64)
    share = w / w.sum()
    mean = np.einsum("n,nd->d", share, dense)
    spread = np.sqrt(np.einsum("n,nd->d", share, (dense - mean) ** 2))
    spread[spread == 0.0] = 1.0
    design = hstack([rows, csr_matrix(((dense - mean) / spread).astype(np.float32))]).tocsr()
    progress(f"the comment gate: logistic regression ({design.shape[0]:,} rows, "
             f"{GATE_ITER} iterations)")
    coef, intercept = fit_softmax(design, y, w, GATE_C, GATE_ITER, classes=2)
    logit = coef[:, 1] - coef[:, 0]
    hashed = np.zeros(BUCKETS, np.float16)
    hashed[active] = logit[:active.size].astype(np.float16)
    scaled = logit[active.size:] / spread
    bias = float(intercept[1] - intercept[0]) - _dot(scaled, mean)
    return hashed, np.concatenate([scaled, [bias]])


def fit_softmax(x: Any, y: npt.NDArray[np.int64], sample_weight: npt.NDArray[np.float64],
                c: float, max_iter: int, classes: int = len(READER_LABELS),
                scale: npt.NDArray[np.float64] | None = None,
                ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Multinomial logistic regression: minimise ``sum_i w_i CE_i + |V|^2 / 2c`` over the
    weights ``W = scale * V`` (element-wise; ``scale`` features x classes, all ones by
    default: :func:`nb_scale` gives each weight its own prior; biases not penalised; divided
    by ``sum w`` for scale) by L-BFGS (:func:`_lbfgs_direction`, a line
    search on the weak Wolfe conditions) for ``max_iter`` iterations from zero weights and the
    weighted log class priors as biases. Its initial inverse Hessian is the inverse of the
    Hessian's diagonal at the start, not a multiple of the identity: the features' curvatures
    differ by orders of magnitude (a common word's against a rare one's), and with them
    scaled the fit is within 0.1 % of its optimum after 100 iterations, where scipy's
    L-BFGS-B was 1.6 % above it after 150.

    One iteration costs two products with the sparse ``x``, in float32 (half the memory
    traffic of float64: the bulk of the time): ``x @ direction`` once, so that every step
    the line search tries is a dense update of the logits, and ``x.T @`` the residuals at the
    step taken. No sum goes through BLAS, whose threads split a dot product differently on
    machines with different numbers of cores: the fit is the same bytes on every one.

    ``x @ direction`` runs feature by feature (the CSR transpose read as CSC: scipy adds each
    feature's column into the logits): the direction's rows are read in order rather than
    jumped between, 2.5 times faster, and each line's sum still runs in feature order, as
    the row-by-row product's does, so the bytes are the same (``x`` with sorted indices, as
    :func:`_matrix` and the slices of it are)."""
    k = classes
    n, features = x.shape
    size = features * k
    if scale is None:
        scale = np.ones((features, k))
    s2 = scale * scale
    xt = x.T.tocsr()
    by_feature = xt.T  # a CSC view of x (no copy): see the docstring
    share = sample_weight / sample_weight.sum()
    reg = 1.0 / (c * sample_weight.sum())
    rows = np.arange(n)
    onehot = np.zeros((n, k))
    onehot[rows, y] = 1.0

    def product(matrix: Any, dense: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return np.asarray(matrix @ dense.astype(np.float32), dtype=np.float64)

    def data_loss(z: npt.NDArray[np.float64]) -> tuple[float, npt.NDArray[np.float64]]:
        # the weighted cross-entropy of logits z and the softmax probabilities
        shifted = z - z.max(axis=1, keepdims=True)
        e = np.exp(shifted)
        total = e.sum(axis=1)
        return _dot(share, np.log(total) - shifted[rows, y]), e / total[:, None]

    prior = np.log(np.maximum(np.bincount(y, weights=share, minlength=k), 1e-12))
    theta = np.concatenate([np.zeros(size), prior - prior.mean()])
    w = theta[:size].reshape(features, k)  # views of theta
    z = product(by_feature, scale * w) + theta[size:]
    loss, p = data_loss(z)
    residual = (p - onehot) * share[:, None]
    gradient = np.concatenate([(scale * product(xt, residual) + reg * w).ravel(),
                               residual.sum(axis=0)])
    # the diagonal of the Hessian at the start (every line at the class priors): a feature's
    # curvature is its weighted square sum, so a rare feature gets its long step at once
    start = np.exp(theta[size:])
    start /= start.sum()
    spread = start * (1.0 - start)
    squares = np.asarray(xt.multiply(xt) @ share.astype(np.float32), dtype=np.float64)
    inverse = 1.0 / np.concatenate([(squares[:, None] * spread * s2 + reg).ravel(), spread])
    memory: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]] = []
    for _ in range(max_iter):
        direction = _lbfgs_direction(gradient, memory, inverse)
        slope = _dot(gradient, direction)
        if slope >= 0.0:  # not a descent direction (rounding): the memory starts afresh
            memory.clear()
            direction = _lbfgs_direction(gradient, memory, inverse)
            slope = _dot(gradient, direction)
        dw = direction[:size]
        moved = product(by_feature, scale * dw.reshape(features, k)) + direction[size:]
        ww, wd, dd = _dot(theta[:size], theta[:size]), _dot(theta[:size], dw), _dot(dw, dw)

        def along(step: float, z: _Array = z, moved: _Array = moved, ww: float = ww,
                  wd: float = wd, dd: float = dd) -> tuple[float, float, _Trial]:
            # the objective and its slope at theta + step * direction, without a sparse product
            trial = z + step * moved
            data, probabilities = data_loss(trial)
            objective = data + 0.5 * reg * (ww + step * (2.0 * wd + step * dd))
            residual = (probabilities - onehot) * share[:, None]
            derivative = float(np.sum(residual * moved)) + reg * (wd + step * dd)
            return objective, derivative, (trial, data, residual)

        step, (z, loss, residual) = _wolfe_step(along, loss + 0.5 * reg * ww, slope, 1.0)
        theta += step * direction
        new = np.concatenate([(scale * product(xt, residual) + reg * w).ravel(),
                              residual.sum(axis=0)])
        s, change = step * direction, new - gradient
        curvature = _dot(s, change)
        if curvature > 1e-12:
            memory.append((s, change, 1.0 / curvature))
            del memory[:-_MEMORY]
        gradient = new
    return scale * theta[:size].reshape(features, k), theta[size:].copy()


_Array = npt.NDArray[np.float64]
#: The logits, the data loss and the weighted residuals at a step of the line search.
_Trial = tuple[_Array, float, _Array]
#: The L-BFGS memory: the last this many steps (scipy's default).
_MEMORY: Final = 10


def _dot(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> float:
    # numpy's own sum of products (einsum does not call BLAS): the same on any core count
    return float(np.einsum("i,i->", a, b))


def _lbfgs_direction(gradient: _Array, memory: Sequence[tuple[_Array, _Array, float]],
                     inverse: _Array) -> _Array:
    """``-H gradient`` for the L-BFGS inverse Hessian of the remembered ``(s, y, 1 / s.y)``
    steps (Nocedal and Wright, algorithm 7.4) from the diagonal ``inverse`` (the inverse of a
    diagonal Hessian), scaled by ``s.y / y.inverse.y`` of the last step."""
    q = -gradient
    term = np.empty_like(q)  # one buffer for the products: no fresh pages for each
    alphas: list[float] = []
    for s, change, rho in reversed(memory):
        alpha = rho * _dot(s, q)
        q -= np.multiply(change, alpha, out=term)
        alphas.append(alpha)
    scale = 1.0
    if memory:
        s, change, rho = memory[-1]
        scale = 1.0 / (rho * _dot(change, np.multiply(inverse, change, out=term)))
    q *= np.multiply(inverse, scale, out=term)
    for (s, change, rho), alpha in zip(memory, reversed(alphas), strict=True):
        q += np.multiply(s, alpha - rho * _dot(change, q), out=term)
    return q


def _wolfe_step(along: Callable[[float], tuple[float, float, _Trial]], value: float,
                slope: float, first: float) -> tuple[float, _Trial]:
    """A step meeting the weak Wolfe conditions (sufficient decrease 1e-4, curvature 0.9) by
    bisection and doubling, from ``first``; the last step that decreased enough if none does
    within 30 tries, or no step."""
    low, high, step = 0.0, math.inf, first
    best: tuple[float, _Trial] | None = None
    for _ in range(30):
        objective, derivative, trial = along(step)
        if objective > value + 1e-4 * step * slope:
            high = step
        else:
            best = (step, trial)
            if derivative >= 0.9 * slope:
                return best
            low = step
        step = 0.5 * (low + high) if high < math.inf else 2.0 * step
    return best if best is not None else (0.0, along(0.0)[2])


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
    """An ``.npz`` numpy reads, with fixed timestamps and order (same arrays, same bytes).

    The members are stored, not deflated: every process that reads a line loads this file,
    and inflating it cost 30 ms of CPU of each start (40 against 10 ms); the wheel, itself a
    zip, deflates it anyway."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name in sorted(arrays):
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(arrays[name]),
                                      allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_FIXED_TIME)
            archive.writestr(info, member.getvalue())
    path.write_bytes(buffer.getvalue())


def reader_f1(reader: SentenceReader, examples: Sequence[Example]) -> dict[str, float]:
    """The reader alone (its top class) on labelled examples."""
    f1 = f1_scores([e.label for e in examples], [reader.read(e.text).top for e in examples])
    return {**f1, "macro": sum(f1.values()) / len(f1)}
