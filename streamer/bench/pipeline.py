"""``kansei bench pipeline``: text -> Expression costs.

Figures (measured, never asserted in tests), per line over a fixed set of chat lines:

``text_us``
    The text step only (:meth:`streamer.pipeline.Pipeline.read`: tokenising, tables,
    lemmas), warm lemma cache; median over lines of the per-line mean.
``synthesis_us``
    Eq. 8-17 and the scaling (:func:`streamer.expression.synthesis.synthesise`).
``analyse_us``
    The whole :meth:`~streamer.pipeline.Pipeline.analyse`, model scoring included.
``cold_text_us``
    The text step for lines of unseen made-up words (cold lemma cache: every token goes to
    the dictionary and through the elongation search).
``ja_first_ms``
    The first Japanese line of the pipeline: the Japanese reader, its tables and the
    segmenter are loaded then (0 when an earlier line loaded them).
``ja_analyse_us``, ``ja_analyse_p99_us``
    :meth:`~streamer.pipeline.Pipeline.analyse` of Japanese chat lines (:data:`JA_LINES`),
    median and 99th percentile of single calls (the issue 23 bound: p99 <= 1 ms).
``line_us``, ``line_p99_us``
    :meth:`~streamer.pipeline.Pipeline.analyse` of the English chat lines, the sentence
    reader and its fusion included: median and 99th percentile of single calls (the issue
    22 bounds: median <= 0.5 ms, p99 <= 1 ms).
``reader_us``
    The sentence reader alone (:meth:`streamer.meaning.reader.SentenceReader.read`), median.
``reader_load_ms``, ``reader_mb``
    Loading the reader's shipped arrays (once per process, with the model), and the memory
    they take.
``corrected_line_us``, ``corrected_line_p99_us``, ``corrected_build_ms``
    The English chat lines read with a channel of :data:`BENCH_CORRECTIONS` corrections
    nudging the sentence reader (:mod:`streamer.corrections.nearest`; every corrected line
    shares words with the lines read, the costly case), the nudge not remembered between
    calls: median and 99th percentile of single calls; and building the corrections' vectors
    and index from scratch (once per channel and start; a new correction adds its own).
``langid_first_ms``, ``langid_mb``
    Loading the language identifier (py3langid's model cut to Latin-script text,
    :mod:`streamer.text.langid_build`; 0 when it was loaded already), and how much the
    process's RSS grew by it.
``ja_mb``, ``ja_dictionary_mb``
    After the Japanese lines: how much the process's anonymous memory grew by them (the
    reader, its tables and caches), and the resident pages of the segmenter's memory-mapped
    dictionary files (file-backed, clean and shared: the OS drops them under pressure; they
    grow with the variety of the lines read). None where ``/proc`` does not tell.
``other_analyse_us``, ``other_analyse_p99_us``
    The same for lines of the other languages of the chat (:data:`OTHER_LINES`: Spanish,
    Portuguese, Indonesian, laughter marks, a French and a Korean line left calm).
``varied_line_us``, ``varied_line_p90_us``, ``varied_line_p99_us``, ``varied_line_max_us``
    :meth:`~streamer.pipeline.Pipeline.analyse` of :data:`VARIED_LINES` English chat lines
    that are not repeated (:func:`varied_lines`: halves of the bundled chat training lines
    joined, so the words recur as in a live chat and the lines do not), single calls:
    median, 90th, 99th percentile and the slowest. The eight lines above, read over and
    over, keep every per-line cost warm; these do not.
``varied_cpu_p99_us``
    The 99th percentile of the same calls' CPU time (this thread's): what the code itself
    costs, without the time the system gave other processes during a call.
``varied_gc_slowest``
    How many of the slowest 1 % of those calls had a garbage collection inside them
    (:data:`gc.callbacks`); ``varied_lines`` says how many lines were read.
``ja_varied_*``
    The same figures for Japanese lines (halves of the bundled Japanese chat lines joined).
"""

from __future__ import annotations

import argparse
import gc
import os
import random
import statistics
import string
import time
from collections.abc import Callable
from functools import partial
from importlib import resources
from typing import Any, Final

from streamer.bench.proc import anonymous_mb, mapped_mb, rss_mb
from streamer.corrections.nearest import ReaderCorrections
from streamer.corrections.table import LABELS, Correction, CorrectionTable
from streamer.expression.synthesis import synthesise
from streamer.meaning.reader import load_reader_file
from streamer.pipeline import Pipeline, load_pipeline
from streamer.text.latin import shared_identifier

__all__ = [
    "BENCH_CORRECTIONS",
    "CHAT_LINES",
    "JA_LINES",
    "OTHER_LINES",
    "VARIED_LINES",
    "report",
    "varied_lines",
]

#: Corrections of the channel ``corrected_line_us`` reads with.
BENCH_CORRECTIONS: Final = 200

#: Distinct lines the ``varied_*`` figures read per language (1,000 with ``--quick``).
VARIED_LINES: Final = 20_000

CHAT_LINES: tuple[str, ...] = (
    "sooo happyyy 😂",
    "that was TERRIFYING!!!",
    "not happy at all",
    "lol i'm so sad",
    "joy merry",
    "omg the ending made me cry :( ugh",
    "i really dont like mondays but the coffee is great",
    "@streamer GG that clutch was insane!!! #hype 🔥🔥",
)

JA_LINES: tuple[str, ...] = (
    "草ｗｗｗ",
    "かわいいーーー！",
    "このホラーゲーム怖すぎる",
    "楽しくなかった",
    "えっ！？今の何",
    "こんばんは、初見です",
    "今日は何のゲームですか？",
    "てぇてぇ KEKW 😂",
)


OTHER_LINES: tuple[str, ...] = (
    "jajaja que miedo",
    "no me gusta nada este jefe",
    "to com muito medo kkkk",
    "wkwkwk lucu banget",
    "gak takut sama sekali",
    "ㅋㅋㅋ 진짜 웃기다",
    "j'ai trop peur",
    "LUL que asco 🤢",
)


def _calls(pipeline: Pipeline, lines: tuple[str, ...], repeat: int, prefix: str
           ) -> dict[str, float]:
    start = time.perf_counter()
    pipeline.analyse(lines[0])
    first = (time.perf_counter() - start) * 1e3
    calls: list[float] = []
    for _ in range(repeat):
        for line in lines:
            begin = time.perf_counter()
            pipeline.analyse(line)
            calls.append((time.perf_counter() - begin) * 1e6)
    calls.sort()
    return {f"{prefix}_first_ms": round(first, 1),
            f"{prefix}_analyse_us": round(statistics.median(calls), 1),
            f"{prefix}_analyse_p99_us": round(calls[int(0.99 * (len(calls) - 1))], 1)}


def _japanese(pipeline: Pipeline, repeat: int) -> dict[str, float | None]:
    before = anonymous_mb()
    figures: dict[str, float | None] = {**_calls(pipeline, JA_LINES, repeat, "ja")}
    after = anonymous_mb()
    figures["ja_mb"] = None if before is None or after is None else round(after - before, 1)
    dictionary = mapped_mb("unidic")
    figures["ja_dictionary_mb"] = None if dictionary is None else round(dictionary, 1)
    return figures


def _others(pipeline: Pipeline, repeat: int) -> dict[str, float]:
    figures = _calls(pipeline, OTHER_LINES, repeat, "other")
    del figures["other_first_ms"]
    return figures


def _single_calls_us(fn: Callable[[str], object], lines: tuple[str, ...], repeat: int,
                     ) -> list[float]:
    calls: list[float] = []
    for _ in range(repeat):
        for line in lines:
            begin = time.perf_counter()
            fn(line)
            calls.append((time.perf_counter() - begin) * 1e6)
    calls.sort()
    return calls


def _reader(pipeline: Pipeline, repeat: int) -> dict[str, float]:
    lines = _single_calls_us(pipeline.analyse, CHAT_LINES, repeat)
    out = {"line_us": round(statistics.median(lines), 1),
           "line_p99_us": round(lines[int(0.99 * (len(lines) - 1))], 1)}
    if pipeline.fusion is None:
        return out
    reader = pipeline.fusion.reader
    alone = _single_calls_us(reader.read, CHAT_LINES, repeat)
    start = time.perf_counter()
    loaded = load_reader_file()
    load_ms = (time.perf_counter() - start) * 1e3
    size = sum(array.nbytes for array in (loaded.weights, loaded.idf, loaded.bias,
                                          loaded.long_weights, loaded.long_bias,
                                          loaded.gate_weights)
               if array is not None)
    return {**out, "reader_us": round(statistics.median(alone), 1),
            "reader_load_ms": round(load_ms, 1), "reader_mb": round(size / 2**20, 1)}


def _corrected(pipeline: Pipeline, repeat: int) -> dict[str, float]:
    junk = _junk_lines(BENCH_CORRECTIONS, seed=22)
    table = CorrectionTable.of(
        Correction(i + 1, "local", f"{CHAT_LINES[i % len(CHAT_LINES)]} {junk[i]}",
                   LABELS[i % len(LABELS)]) for i in range(BENCH_CORRECTIONS))
    nearest = ReaderCorrections(table)
    start = time.perf_counter()
    nearest.similarities("")  # builds the vectors and their index
    build_ms = (time.perf_counter() - start) * 1e3
    adjusted = pipeline.with_adjust(nearest)

    def read(line: str) -> object:
        nearest.nudge.cache_clear()  # a new line each time, as in a live chat
        return adjusted.analyse(line)

    calls = _single_calls_us(read, CHAT_LINES, repeat)
    return {"corrected_line_us": round(statistics.median(calls), 1),
            "corrected_line_p99_us": round(calls[int(0.99 * (len(calls) - 1))], 1),
            "corrected_build_ms": round(build_ms, 1)}


def _per_call_us(fn: Callable[[], object], repeat: int) -> float:
    start = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - start) / repeat * 1e6


def _junk_lines(count: int, seed: int = 2003) -> list[str]:
    rng = random.Random(seed)

    def word() -> str:
        return "".join(rng.choice(string.ascii_lowercase) * rng.choice((1, 1, 3)) for _ in
                       range(rng.randint(3, 9)))

    return [" ".join(word() for _ in range(12)) for _ in range(count)]


def _bundled_texts(*names: str) -> list[str]:
    """The texts of bundled ``label<TAB>text`` files (streamer/meaning/data)."""
    data = resources.files("streamer.meaning.data")
    out = []
    for name in names:
        for line in data.joinpath(name).read_text(encoding="utf-8").splitlines():
            if line and not line.startswith("#") and "\t" in line:
                out.append(line.split("\t", 1)[1])
    return out


def varied_lines(language: str, count: int, seed: int = 22) -> list[str]:
    """``count`` distinct chat lines (seeded): the first half of one bundled line joined to
    the second half of another, by words in English, by characters in Japanese."""
    if language == "ja":
        texts = _bundled_texts("chat_ja_dev.tsv", "chat_ja_styles_dev.tsv")
        halves = [(t[: len(t) // 2], t[len(t) // 2 :]) for t in texts if len(t) > 1]
        glue = ""
    else:
        texts = _bundled_texts("reader_chat_train.tsv", "reader_chat_styles_train.tsv")
        words = [t.split() for t in texts if len(t.split()) > 1]
        halves = [(" ".join(w[: len(w) // 2]), " ".join(w[len(w) // 2 :])) for w in words]
        glue = " "
    rng = random.Random(seed)
    out: dict[str, None] = {}
    while len(out) < count:
        out[rng.choice(halves)[0] + glue + rng.choice(halves)[1]] = None
    return list(out)


def _varied(pipeline: Pipeline, lines: list[str], prefix: str) -> dict[str, float | int]:
    collections: list[tuple[float, float]] = []  # (start, end) of each garbage collection
    started = [0.0]

    def watch(phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            started[0] = time.perf_counter()
        else:
            collections.append((started[0], time.perf_counter()))

    calls: list[tuple[float, float, float]] = []  # (wall, start, end)
    cpu: list[float] = []
    clock, thread = time.perf_counter, time.thread_time
    gc.callbacks.append(watch)
    try:
        for line in lines:
            used = thread()
            begin = clock()
            pipeline.analyse(line)
            end = clock()
            cpu.append((thread() - used) * 1e6)
            calls.append(((end - begin) * 1e6, begin, end))
    finally:
        gc.callbacks.remove(watch)
    walls = sorted(c[0] for c in calls)
    cpu.sort()
    slowest = sorted(calls, reverse=True)[: max(1, len(calls) // 100)]
    inside = sum(any(begin <= a and b <= end for a, b in collections)
                 for _, begin, end in slowest)
    return {f"{prefix}_lines": len(lines),
            f"{prefix}_line_us": round(statistics.median(walls), 1),
            f"{prefix}_line_p90_us": round(walls[int(0.90 * (len(walls) - 1))], 1),
            f"{prefix}_line_p99_us": round(walls[int(0.99 * (len(walls) - 1))], 1),
            f"{prefix}_line_max_us": round(walls[-1], 1),
            f"{prefix}_cpu_p99_us": round(cpu[int(0.99 * (len(cpu) - 1))], 1),
            f"{prefix}_gc_slowest": inside}


def measure(pipeline: Pipeline, quick: bool = False) -> dict[str, Any]:
    repeat = 50 if quick else 500
    start, rss = time.perf_counter(), rss_mb()
    shared_identifier().load()  # before any line of two words loads it
    langid_ms = (time.perf_counter() - start) * 1e3
    loaded = rss_mb()
    langid_mb = None if rss is None or loaded is None else round(loaded - rss, 1)
    for line in CHAT_LINES:  # warm the lemma cache
        pipeline.analyse(line)
    text = [_per_call_us(partial(pipeline.read, line), repeat) for line in CHAT_LINES]
    full = [_per_call_us(partial(pipeline.analyse, line), repeat) for line in CHAT_LINES]
    correlations = [pipeline.analyse(line).correlations for line in CHAT_LINES]
    synth = [_per_call_us(partial(synthesise, c, pipeline.params), repeat) for c in correlations]
    reader = _reader(pipeline, repeat // 5)
    corrected = _corrected(pipeline, repeat // 5) if pipeline.fusion is not None else {}
    others = _others(pipeline, repeat // 5)
    japanese = _japanese(pipeline, repeat // 5)
    count = 1_000 if quick else VARIED_LINES
    varied = {**_varied(pipeline, varied_lines("en", count), "varied"),
              **_varied(pipeline, varied_lines("ja", count), "ja_varied")}
    junk = _junk_lines(20 if quick else 200)
    start = time.perf_counter()
    for line in junk:
        pipeline.read(line)
    cold = (time.perf_counter() - start) / len(junk) * 1e6
    return {
        "model": pipeline.model.name,
        "lines": len(CHAT_LINES),
        "repeat": repeat,
        "text_us": round(statistics.median(text), 1),
        "text_us_max": round(max(text), 1),
        "synthesis_us": round(statistics.median(synth), 1),
        "analyse_us": round(statistics.median(full), 1),
        "analyse_us_max": round(max(full), 1),
        "cold_text_us": round(cold, 1),
        "cold_lines": len(junk),
        **reader,
        **corrected,
        **japanese,
        "langid_first_ms": round(langid_ms, 1),
        "langid_mb": langid_mb,
        **others,
        **varied,
        "load_average": list(os.getloadavg()),
    }


def report(args: argparse.Namespace) -> dict[str, Any]:
    """The JSON-ready figures for the default model, warmed as ``kansei serve`` warms it."""
    pipeline = load_pipeline("default", progress=False)
    pipeline.warm()
    return measure(pipeline, quick=bool(args.quick))
