"""`kansei train` rebuilds the shipped sentence reader byte for byte from the data in the
repository (GoEmotions train in tests/data/goemotions and the shipped chat lines)."""

from __future__ import annotations

import hashlib
import os
import random
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from streamer.cli import main
from streamer.meaning.reader import (
    BUCKETS,
    GATE_FEATURES,
    READER_FILE,
    READER_LABELS,
    reader_from_arrays,
)
from streamer.meaning.train import (
    CHAT_TRAIN,
    CHAT_WEIGHT,
    MAX_ITER,
    SHARPNESS,
    Example,
    arrays_digest,
    chat_train,
    fit_softmax,
    nb_scale,
    read_labelled,
    train_arrays,
    write_arrays,
)

ROOT = Path(__file__).resolve().parents[2]

DATA = resources.files("streamer.meaning.data")
#: The chat sets figures are measured on: no line of the newer training files may be in one.
MEASURED = ("chat_dev.tsv", "chat_test.tsv", "reader_chat_dev.tsv", "reader_chat_styles_dev.tsv",
            "reader_chat_situations_dev.tsv", "reader_chat_test.tsv", "chat_holdout.tsv",
            "chat_ja_dev.tsv", "chat_ja_test.tsv", "chat_ja_styles_dev.tsv",
            "chat_ja_styles_test.tsv", "chat_ja_holdout.tsv", "chat_ja_situations_dev.tsv")


def _lines(name: str) -> list[Example]:
    return read_labelled(DATA.joinpath(name).read_text("utf-8"))


def test_every_chat_training_file_is_read_with_the_chat_weight() -> None:
    examples = chat_train()
    per_file = [_lines(name) for name in CHAT_TRAIN]
    assert "reader_chat_styles_train.tsv" in CHAT_TRAIN
    assert all(len(lines) >= 200 for lines in per_file)
    assert [e.text for e in examples] == [e.text for lines in per_file for e in lines]
    assert {e.weight for e in examples} == {CHAT_WEIGHT}
    assert {e.label for e in examples} == set(READER_LABELS)


def test_the_styles_training_lines_are_balanced_and_never_measured_on() -> None:
    lines = _lines("reader_chat_styles_train.tsv")
    share = {label: sum(e.label == label for e in lines) / len(lines) for label in READER_LABELS}
    assert 0.2 <= share["neutral"] <= 0.3
    assert all(0.1 <= share[label] <= 0.15 for label in READER_LABELS if label != "neutral")
    trained = {e.text.lower() for name in CHAT_TRAIN for e in _lines(name)}
    styles = {e.text.lower() for e in lines}
    assert len(styles) == len(lines)  # no line twice
    for name in MEASURED:
        measured = {e.text.lower() for e in _lines(name)}
        assert not styles & measured, name
    # the styles dev set measures generalisation: none of its lines is trained on
    assert not trained & {e.text.lower() for e in _lines("reader_chat_styles_dev.tsv")}


def test_the_japanese_training_lines_are_balanced_and_japanese() -> None:
    from streamer.text.japanese import is_japanese

    lines = _lines("reader_chat_ja_train.tsv")
    assert len(lines) >= 1200 and len({e.text.lower() for e in lines}) == len(lines)
    count = {label: sum(e.label == label for e in lines) for label in READER_LABELS}
    assert 0.2 <= count["neutral"] / len(lines) <= 0.3
    assert all(count[label] >= 150 for label in READER_LABELS)
    # romaji, kaomoji and English mixed in, but mostly lines the Japanese reader reads
    assert sum(is_japanese(e.text) for e in lines) >= 0.9 * len(lines)


def test_the_japanese_scenes_lines_are_many_balanced_japanese_and_new() -> None:
    # issue 22, step 20: Japanese lines in some eighty more styles and voices, the feeling
    # often in the situation; none a line of another file or of a measured set
    from streamer.text.japanese import is_japanese

    name = "reader_chat_ja_scenes_train.tsv"
    assert name in CHAT_TRAIN
    _a_new_batch(name, 1400, (0.25, 0.31), (0.105, 0.15))
    lines = _lines(name)
    assert sum(is_japanese(e.text) for e in lines) >= 0.9 * len(lines)


def test_the_situations_lines_are_many_and_lean_on_the_weakest_classes() -> None:
    # issue 22: fear and anger were the weakest classes; calm chat must stay calm
    lines = _lines("reader_chat_situations_train.tsv")
    assert "reader_chat_situations_train.tsv" in CHAT_TRAIN
    assert len(lines) >= 1500
    assert len({e.text.lower() for e in lines}) == len(lines)  # no line twice
    count = {label: sum(e.label == label for e in lines) for label in READER_LABELS}
    assert count["fear"] >= 250 and count["anger"] >= 250
    assert 0.25 <= count["neutral"] / len(lines) <= 0.3
    assert all(count[label] >= 150 for label in READER_LABELS)
    # the situations dev set is in other styles and never trained on
    trained = {e.text.lower() for name in CHAT_TRAIN for e in _lines(name)}
    assert not trained & {e.text.lower() for e in _lines("reader_chat_situations_dev.tsv")}
def test_the_calm_training_lines_teach_calm_chat_facts_against_felt_situations() -> None:
    # issue 22: the reader took a calmly said game fact or instruction for a situation; this
    # file holds many such calm lines and, of the same shapes, lines whose situation is felt
    lines = _lines("reader_chat_calm_train.tsv")
    neutral = [e for e in lines if e.label == "neutral"]
    assert len(neutral) >= 800
    assert len(lines) - len(neutral) >= 400
    assert {e.label for e in lines} == set(READER_LABELS)
    assert len({e.text.lower() for e in lines}) == len(lines)  # no line twice
    other = {e.text.lower() for name in CHAT_TRAIN if name != "reader_chat_calm_train.tsv"
             for e in _lines(name)}
    assert not other & {e.text.lower() for e in lines}


def _a_new_batch(name: str, at_least: int, neutral: tuple[float, float],
                 each: tuple[float, float]) -> None:
    """A batch of chat training lines written for styles no other file names: many, no line
    twice, calm and the emotions in the shares given, no line of another training file or
    of a measured set (counted only: a failure must not print the held-out sets' lines)."""
    lines = _lines(name)
    assert len(lines) >= at_least
    batch = {e.text.lower() for e in lines}
    assert len(batch) == len(lines)  # no line twice
    share = {label: sum(e.label == label for e in lines) / len(lines) for label in READER_LABELS}
    assert neutral[0] <= share["neutral"] <= neutral[1]
    assert all(each[0] <= share[label] <= each[1] for label in READER_LABELS if label != "neutral")
    for other in (*[n for n in CHAT_TRAIN if n != name], *MEASURED):
        assert len(batch & {e.text.lower() for e in _lines(other)}) == 0, other


def test_the_variety_lines_are_many_balanced_and_new() -> None:
    # issue 22: felt lines in styles nobody here had written were read as calm; this file
    # holds lines in some seventy more styles, about 30 % calm, the emotions even
    # (model card, step 9).
    assert "reader_chat_variety_train.tsv" in CHAT_TRAIN
    _a_new_batch("reader_chat_variety_train.tsv", 1200, (0.22, 0.32), (0.11, 0.14))


def test_the_breadth_lines_are_many_balanced_and_new() -> None:
    # issue 22: a second batch in some eighty more styles no other file names, about 33 %
    # calm, the emotions even (model card, step 12)
    assert "reader_chat_breadth_train.tsv" in CHAT_TRAIN
    _a_new_batch("reader_chat_breadth_train.tsv", 1500, (0.26, 0.34), (0.105, 0.13))


def test_the_range_lines_are_many_balanced_and_new() -> None:
    # issue 22: a third batch in some eighty more styles and writing voices no other file
    # names, about 32 % calm, the emotions even (model card, step 13)
    assert "reader_chat_range_train.tsv" in CHAT_TRAIN
    _a_new_batch("reader_chat_range_train.tsv", 1500, (0.26, 0.34), (0.105, 0.13))


def test_the_reach_lines_are_many_balanced_and_new() -> None:
    # issue 22: a fourth batch in some eighty-five more styles and voices no other file names,
    # about 31 % calm, the emotions even with fear and anger a little ahead, the weakest on
    # hidden sets (model card, steps 15 and 16)
    assert "reader_chat_reach_train.tsv" in CHAT_TRAIN
    _a_new_batch("reader_chat_reach_train.tsv", 1500, (0.24, 0.32), (0.105, 0.13))
    lines = _lines("reader_chat_reach_train.tsv")
    count = {label: sum(e.label == label for e in lines) for label in READER_LABELS}
    assert min(count["fear"], count["anger"]) >= max(
        count[label] for label in READER_LABELS if label not in ("fear", "anger", "neutral"))


def test_the_voices_lines_are_many_balanced_and_new() -> None:
    # issue 22: a fifth batch in some ninety more styles and voices no other file names,
    # about 29 % calm, the emotions even with fear and anger a little ahead, the feeling
    # often in the situation rather than in a word (model card, step 17)
    name = "reader_chat_voices_train.tsv"
    assert name in CHAT_TRAIN
    _a_new_batch(name, 1800, (0.26, 0.32), (0.105, 0.135))
    lines = _lines(name)
    count = {label: sum(e.label == label for e in lines) for label in READER_LABELS}
    assert min(count["fear"], count["anger"]) > max(
        count[label] for label in READER_LABELS if label not in ("fear", "anger", "neutral"))


def test_the_scenes_lines_are_many_balanced_and_new() -> None:
    # issue 22: a sixth batch in some eighty more styles; left out at step 18 (it took the
    # calm shares down), trained on since step 20, with step 19's naive-Bayes prior (model card)
    name = "reader_chat_scenes_train.tsv"
    assert name in CHAT_TRAIN
    _a_new_batch(name, 1800, (0.26, 0.32), (0.105, 0.135))


def test_step_21s_lines_are_many_balanced_new_and_kept_out_of_the_training() -> None:
    # issue 22, step 21: an English and a Japanese batch measured and not trained on (the
    # English one took the styles and situations sets down, the Japanese one a calm line of
    # two Japanese dev sets for two more felt lines on top of two others: model card, step 21)
    from streamer.text.japanese import is_japanese

    for name in ("reader_chat_tones_train.tsv", "reader_chat_ja_voices_train.tsv"):
        assert name not in CHAT_TRAIN
    _a_new_batch("reader_chat_tones_train.tsv", 1800, (0.26, 0.32), (0.105, 0.135))
    _a_new_batch("reader_chat_ja_voices_train.tsv", 1400, (0.25, 0.31), (0.105, 0.15))
    lines = _lines("reader_chat_ja_voices_train.tsv")
    assert sum(is_japanese(e.text) for e in lines) >= 0.9 * len(lines)


def test_no_chat_training_line_is_a_line_figures_are_measured_on() -> None:
    for name in CHAT_TRAIN:
        trained = {e.text.lower() for e in _lines(name)}
        for measured in MEASURED:
            # a count only: a failure must not print the held-out sets' lines
            shared = len(trained & {e.text.lower() for e in _lines(measured)})
            assert shared == 0, (name, measured, shared)


@pytest.mark.slow  # fits a 2^18-feature regression twice: seconds
def test_the_same_examples_give_the_same_bytes(tmp_path: Path) -> None:
    examples = [Example("so scared of the dark", "fear"), Example("i love this", "happiness"),
                Example("what game is this", "neutral"), Example("go away", "anger")] * 3
    first, second = train_arrays(examples), train_arrays(examples)
    assert arrays_digest(first) == arrays_digest(second)
    write_arrays(tmp_path / "a.npz", first)
    write_arrays(tmp_path / "b.npz", second)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    with np.load(tmp_path / "a.npz") as loaded:
        assert arrays_digest({k: loaded[k] for k in loaded.files}) == arrays_digest(first)


@pytest.mark.slow  # fits a 2^18-feature regression twice: seconds
def test_the_fitted_logits_are_sharpened_and_the_top_class_kept() -> None:
    # issue 22, step 8: the shipped reader's logits are the fit's times SHARPNESS (a softmax
    # temperature below 1): surer probabilities, the same top class
    examples = [Example("so scared of the dark", "fear"), Example("i love this", "happiness"),
                Example("what game is this", "neutral"), Example("go away", "anger")] * 3
    plain = train_arrays(examples, max_iter=30, sharpness=1.0)
    sharp = train_arrays(examples, max_iter=30)
    assert SHARPNESS > 1.0
    assert np.allclose(sharp["bias"], SHARPNESS * plain["bias"], rtol=1e-6)
    rows = np.flatnonzero(np.abs(plain["weights"]).sum(axis=1))
    assert rows.size > 0
    assert np.allclose(sharp["weights"][rows].astype(np.float64),
                       SHARPNESS * plain["weights"][rows].astype(np.float64), rtol=2e-3, atol=1e-4)
    before, after = reader_from_arrays(plain), reader_from_arrays(sharp)
    for e in examples[:4]:
        assert after.read(e.text).top == before.read(e.text).top == e.label
        assert after.read(e.text).scores[e.label] > before.read(e.text).scores[e.label]


@pytest.mark.slow  # fits a 2^18-feature regression three times: seconds
def test_the_long_line_reader_is_fitted_on_the_comments_alone() -> None:
    # issue 22, step 10: GoEmotions comments (Example.comment) train a second reader over the
    # same features; the chat lines only the main one
    chat = [Example("so scared of the dark", "fear"), Example("i love this", "happiness"),
            Example("what game is this", "neutral"), Example("go away", "anger")] * 3
    comments = [Example("the dark scares me", "fear", comment=True),
                Example("i hate this", "anger", comment=True)] * 3 + [
                Example("what game is this", "happiness", comment=True)]
    alone = train_arrays(chat, max_iter=30)
    assert "long_weights" not in alone and "long_bias" not in alone
    arrays = train_arrays(chat + comments, max_iter=30)
    assert arrays["long_weights"].shape == arrays["weights"].shape
    assert arrays["long_weights"].dtype == np.float16 and arrays["long_bias"].shape == (7,)
    only = train_arrays(comments, max_iter=30)  # comments alone: one reader is enough
    assert "long_weights" not in only
    reader = reader_from_arrays(arrays)
    line = "what game is this"
    assert reader.long_weights is not None and reader.long_bias is not None
    assert reader.read(line).top == "neutral"  # three chat lines outvote one comment
    from streamer.meaning.reader import line_features, tfidf

    index, values = tfidf(line_features(line), reader.idf)
    long = values @ reader.long_weights[index].astype(np.float32) + reader.long_bias
    assert READER_LABELS[int(np.argmax(long))] == "happiness"  # the comments' reading


@pytest.mark.slow  # fits a 2^18-feature regression three times: seconds
def test_the_comment_gate_learns_the_comments_from_the_chat_lines(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # issue 22, step 14: a two-class fit of the comments against the chat lines, its hashed
    # weights over the reader's features and its GATE_FEATURES weights and bias
    from streamer.meaning import reader as module

    chat = [Example("so scared of the dark", "fear"), Example("i love this", "happiness"),
            Example("what game is this", "neutral"), Example("go away", "anger")] * 3
    comments = [Example("The dark has always scared me, honestly.", "fear", comment=True),
                Example("I hate this, and I hate that they did it.", "anger", comment=True),
                Example("Nobody asked, but this is a great point.", "happiness",
                        comment=True)] * 3
    assert "gate_weights" not in train_arrays(chat, max_iter=30)
    arrays = train_arrays(chat + comments, max_iter=30)
    assert arrays["gate_weights"].shape == (BUCKETS,)
    assert arrays["gate_weights"].dtype == np.float16
    assert arrays["comment_gate"].shape == (len(GATE_FEATURES) + 1,)
    assert arrays["comment_gate"].dtype == np.float64
    reader = reader_from_arrays(arrays)
    monkeypatch.setattr(module, "COMMENT_FLOOR", 0.0)  # the gate's probability itself
    low = max(reader.comment(e.text) for e in chat)
    assert low < 0.5 < min(reader.comment(e.text) for e in comments)
    # a chat line closed by a full stop was trained on as chat too
    assert reader.comment("so scared of the dark.") < 0.5


def _made_up_lines(count: int) -> list[Example]:
    # lines of made-up words, common and rare ones as in text, each class with its cue word
    rng = random.Random(7)
    words = [a + b + c for a in "bcdfgklmnprst" for b in "aeiou" for c in "nrstlmk"]
    use = [1.0 / (rank + 1) for rank in range(len(words))]
    return [Example(" ".join(rng.choices(words, use, k=8)
                             + ([words[3 * (i % 7)]] if rng.random() < 0.7 else [])),
                    READER_LABELS[i % 7]) for i in range(count)]


_DIGEST_IN_A_CHILD = """
import sys
from streamer.meaning.train import Example, arrays_digest, train_arrays
lines = [line.split("\\t") for line in sys.stdin.read().splitlines()]
print(arrays_digest(train_arrays([Example(text, label) for label, text in lines],
                                 max_iter=30)))
"""


@pytest.mark.slow  # two child processes that fit a 12,000-feature regression: seconds
def test_the_fit_is_the_same_bytes_whatever_the_number_of_blas_threads() -> None:
    # BLAS splits a long dot product among its threads, so a fit whose sums went through it
    # (scipy's L-BFGS-B) gave other bytes on a machine with another number of cores; the
    # threads can only differ on a machine with two cores or more
    lines = "\n".join(f"{e.label}\t{e.text}" for e in _made_up_lines(5000)).encode()
    digests = set()
    for threads in ("1", "2"):
        env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": threads,
               "OMP_NUM_THREADS": threads, "MKL_NUM_THREADS": threads}
        done = subprocess.run([sys.executable, "-c", _DIGEST_IN_A_CHILD], input=lines,
                              capture_output=True, env=env, timeout=300, check=True)
        digests.add(done.stdout.strip())
    assert len(digests) == 1


@pytest.mark.slow  # fits a 12,000-feature regression three times: seconds
def test_a_feature_that_tells_a_class_apart_may_weigh_more_for_it() -> None:
    # issue 22, step 19: the naive-Bayes prior (nb_scale) lets a feature that only one
    # class's lines have take a larger weight for that class than one every line has
    from scipy.sparse import csr_matrix

    # features: 0 in every line, 1 in the fear lines only, 2 in half the lines of each class
    rows = [[0, 1], [0, 1, 2], [0], [0, 2]] + [[0], [0, 2]] * 6
    y = np.asarray([2, 2, 0, 0] + [0, 5] * 6)
    x = csr_matrix((np.ones(sum(map(len, rows))), np.concatenate(rows),
                    np.cumsum([0] + [len(r) for r in rows])), shape=(len(rows), 3))
    scale = nb_scale(x, y, np.ones(len(rows)))
    fear = READER_LABELS.index("fear")
    assert scale.shape == (3, len(READER_LABELS))
    assert scale[1, fear] > 2 * scale[0, fear] > 0.0
    assert scale[1, fear] > scale[1, READER_LABELS.index("happiness")]
    assert np.all(np.isfinite(scale)) and np.all(scale >= 0.0)


@pytest.mark.parametrize("scaled", [False, True])
def test_the_fit_has_converged_where_it_stops(scaled: bool) -> None:
    # the figures must not depend on the path an optimiser took: a third of MAX_ITER gets
    # within 1e-4 of the optimum on lines of common and rare words (scipy's L-BFGS-B was
    # 1 % above it there: its rare words' weights move slowly without the diagonal scaling)
    from scipy.sparse import csr_matrix

    examples = _made_up_lines(3000)
    arrays = train_arrays(examples, max_iter=1, sharpness=1.0)
    from streamer.meaning.reader import line_features, tfidf

    rows = [tfidf(line_features(e.text), arrays["idf"]) for e in examples]
    active = np.unique(np.concatenate([index for index, _ in rows]))
    x = csr_matrix((np.concatenate([values for _, values in rows]),
                    np.searchsorted(active, np.concatenate([index for index, _ in rows])),
                    np.cumsum([0] + [len(index) for index, _ in rows])))
    y = np.asarray([READER_LABELS.index(e.label) for e in examples])
    weight = np.ones(len(examples))

    # the shipped fit scales each weight's prior (nb_scale); its penalty is on coef / scale
    scale = nb_scale(x, y, weight) if scaled else np.ones((x.shape[1], len(READER_LABELS)))

    def objective(iterations: int) -> float:
        coef, intercept = fit_softmax(x, y, weight, 4.0, iterations,
                                      scale=scale if scaled else None)
        z = np.asarray(x @ coef, dtype=np.float64) + intercept
        z -= z.max(axis=1, keepdims=True)
        loss = np.log(np.exp(z).sum(axis=1)) - z[np.arange(len(y)), y]
        v = np.divide(coef, scale, out=np.zeros_like(coef), where=scale > 0)
        return float(loss.mean()) + float(np.sum(v * v)) / (2 * 4.0 * len(y))

    optimum = objective(2 * MAX_ITER)
    assert 0.0 <= objective(MAX_ITER // 3) - optimum < 1e-4 * optimum

    def gradient(coef: np.ndarray, intercept: np.ndarray) -> float:
        # the objective's gradient in the penalised weights (coef / scale), computed here
        z = np.asarray(x @ coef, dtype=np.float64) + intercept
        z -= z.max(axis=1, keepdims=True)
        p = np.exp(z)
        p /= p.sum(axis=1, keepdims=True)
        p[np.arange(len(y)), y] -= 1.0
        v = np.divide(coef, scale, out=np.zeros_like(coef), where=scale > 0)
        return float(np.linalg.norm(scale * np.asarray(x.T @ p) / len(y) + v / (4.0 * len(y))))

    coef, intercept = fit_softmax(x, y, weight, 4.0, MAX_ITER, scale=scale if scaled else None)
    start = gradient(np.zeros_like(coef), intercept)
    assert gradient(coef, intercept) < 1e-3 * start


@pytest.mark.slow
def test_kansei_train_rebuilds_the_shipped_weights(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Through the child that trains with numpy's kernels pinned (:mod:`streamer.meaning.kernels`),
    as on a machine with AVX-512, whatever this one has: the child runs the same training as
    an AVX2 machine runs in-process, and its output reaches the caller's stdout."""
    from streamer.cli import train_cmd

    monkeypatch.setattr(train_cmd, "_kernels_to_pin", lambda: ["AVX512_ANY"])
    out = tmp_path / "reader.npz"
    assert main(["train", "--goemotions", str(ROOT / "tests" / "data" / "goemotions"),
                 "--out", str(out)]) == 0
    captured = capsys.readouterr()
    printed = captured.out
    assert "AVX512_ANY kernels" in captured.err
    assert "GoEmotions dev" in printed and "macro-F1" in printed
    shipped = resources.files("streamer.meaning.data").joinpath(READER_FILE).read_bytes()
    assert hashlib.sha256(out.read_bytes()).hexdigest() == hashlib.sha256(shipped).hexdigest()
    assert "byte for byte: yes" in printed


@pytest.mark.slow  # reads GoEmotions and scores its dev split: seconds
@pytest.mark.parametrize("changed", [False, True])
def test_a_rebuild_onto_the_shipped_file_compares_with_what_was_there(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
        changed: bool) -> None:
    """``kansei train --out`` the shipped file itself (a checkout's rebuild): "byte for
    byte" compares the new weights with the file as it was, not with themselves. The fit
    is replaced by the shipped arrays (changed: one weight moved), so no training runs."""
    from streamer.cli import train_cmd
    from streamer.meaning import train as train_module

    package = tmp_path / "data"
    package.mkdir()
    for name in (READER_FILE, "reader_chat_dev.tsv", "reader_chat_styles_dev.tsv",
                 "reader_chat_situations_dev.tsv", "chat_dev.tsv"):
        (package / name).write_bytes(DATA.joinpath(name).read_bytes())
    with np.load(package / READER_FILE) as loaded:
        arrays = {k: loaded[k].copy() for k in loaded.files}
    if changed:
        weights = next(k for k, v in arrays.items() if v.dtype.kind == "f" and v.size > 1)
        arrays[weights].flat[0] += 1.0
    monkeypatch.setattr(train_module, "train_arrays", lambda examples, progress: arrays)
    monkeypatch.setattr(train_cmd, "_package_data", lambda: package)
    monkeypatch.setattr(train_cmd, "_kernels_to_pin", list)  # the fit replaced: in-process
    out = package / READER_FILE
    assert main(["train", "--goemotions", str(ROOT / "tests" / "data" / "goemotions"),
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"byte for byte: {'no' if changed else 'yes'}" in printed


def test_the_pinned_environment_turns_numpys_wider_kernels_off_in_a_fresh_process() -> None:
    """Where numpy would use AVX-512 kernels (whose rounding gives other weights), the
    environment ``kansei train`` gives its child turns them off, keeping what the user had
    already turned off; the child's numpy then uses none of them."""
    from streamer.meaning.kernels import DISABLE, pinned_environment

    assert pinned_environment({DISABLE: "X86_V3"})[DISABLE].split()[0] == "X86_V3"
    probe = ("from streamer.meaning.kernels import wider_kernels; "
             "import numpy; print(wider_kernels(), numpy.ones(3).sum())")
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, env=pinned_environment(),
                         capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[] 3.0"
