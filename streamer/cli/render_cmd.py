"""``kansei render``: the face for a text (or explicit AUs) as a still or a video clip.

A still shows the expression at its peak (the target AU intensities); a clip shows the engine's
envelope over time (attack, hold, release, blinks, head and eyes) sampled from
:class:`Animator` at ``--fps``: H.264 ``.mp4``, VP9 ``.webm`` (transparent with
``--transparent``) or ``.gif``, all of which play in a browser.

``--speak`` mouths the text through the clip as the engine does for a spoken line (visemes
from the pronouncing dictionary, at a natural rate or over ``--duration`` seconds), so a clip
of a spoken line moves its mouth; a still cannot, and ``--au`` has no words to say.

A text with no known word is an error (exit 1), with the same one-line message as
``kansei au``: a neutral clip would look like a success.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path
from typing import Any, TextIO

from streamer.cli.commands import HelpFormatter, summary
from streamer.errors import ConfigError, InputError
from streamer.vocab import AU_NAMES, EMOTIONS, au_name

__all__ = ["parse_au_spec", "parse_size", "register", "run"]

#: The engine's default frame rate (streamer.engine.Engine).
DEFAULT_FPS = 60.0
_SIZE = re.compile(r"^\s*(\d+)\s*(?:[xX]\s*(\d+))?\s*$")


def parse_size(text: str) -> tuple[int, int]:
    """``"512"`` -> (512, 512); ``"640x480"`` -> (640, 480)."""
    m = _SIZE.match(text)
    if not m:
        raise argparse.ArgumentTypeError(f"expected N or WxH, got {text!r}")
    w = int(m.group(1))
    h = int(m.group(2)) if m.group(2) else w
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise argparse.ArgumentTypeError("width and height must be within 16-4096")
    return w, h


def parse_au_spec(text: str) -> dict[str, float]:
    """``"AU06=1,AU12=0.8"`` or ``"6+12"`` (full intensity) -> AU intensities."""
    out: dict[str, float] = {}
    for part in re.split(r"[,+\s]+", text.strip()):
        if not part:
            continue
        name, _, value = part.partition("=")
        digits = name.strip().upper().removeprefix("AU")
        if not digits.isdigit() or au_name(int(digits)) not in AU_NAMES:
            raise ConfigError(f"unknown AU {name!r} (known: {', '.join(AU_NAMES)})")
        try:
            level = float(value) if value else 1.0
        except ValueError as exc:
            raise ConfigError(f"bad intensity {value!r} for {name}") from exc
        if not (math.isfinite(level) and 0.0 <= level <= 1.0):
            raise ConfigError(f"intensity of {name} must be within 0-1, got {value}")
        out[au_name(int(digits))] = level
    if not out:
        raise ConfigError("--au needs at least one AU, e.g. --au 6+12 or --au AU12=0.8")
    return out


def register(subparsers: Any) -> None:
    from streamer.expression.params import add_synthesis_flags
    from streamer.face.model import FACES

    faces = ", ".join(FACES)
    p = subparsers.add_parser(
        "render",
        help=summary("render"),
        description=(
            "Draw the face a text would show: a picture of the expression at its peak\n"
            "(.png, .jpg, .webp) or a video of it coming and going (.mp4 H.264, .webm VP9,\n"
            ".gif) that plays in any browser, OBS and chat apps. --transparent gives a PNG\n"
            "or WebM with an alpha channel for overlays; --speak makes the mouth say the\n"
            "text, as for a line read out by a voice. A text with no known word is an\n"
            "error (exit 1), as with `kansei au`; --au draws chosen Action Units instead."
        ),
        epilog=(
            "examples:\n"
            "  kansei render 'joy merry' -o happy.png\n"
            "  kansei render 'what a surprise' --face anime -o surprise.mp4\n"
            "  kansei render 'sorrow' --face anime --transparent -o sad.webm\n"
            "  kansei render 'so happy to see you all' --speak -o hello.mp4\n"
            "  kansei render 'what a day' --speak --duration 2.5 -o line.webm\n"
            "  kansei render --au 6+12 --size 320 -o smile.gif\n"
            "  kansei render 'このゲーム怖すぎる' --caption -o scared.png"
        ),
        formatter_class=HelpFormatter,
    )
    p.add_argument("text", nargs="?", help="impression words, e.g. 'joy merry'")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        type=Path,
        help="face.png (picture), clip.mp4, clip.webm or clip.gif (video)",
    )
    p.add_argument(
        "--au", metavar="SPEC", help="explicit AUs instead of TEXT: '6+12' or 'AU12=0.8,AU06=1'"
    )
    p.add_argument(
        "--size",
        type=parse_size,
        default=(512, 512),
        metavar="N|WxH",
        help="image size in pixels (default 512)",
    )
    p.add_argument(
        "--fps",
        type=float,
        default=None,
        help=f"video frame rate (default {DEFAULT_FPS:g}, the engine's; 25 for .gif)",
    )
    p.add_argument(
        "--labels", action="store_true", help="caption the strongest emotions of the mix"
    )
    p.add_argument(
        "--caption",
        action="store_true",
        help="draw TEXT along the top of the picture, in any script (Japanese, Chinese, "
        "Korean need a CJK font: found per OS, or --font)",
    )
    p.add_argument(
        "--font",
        type=Path,
        metavar="FILE",
        help="the .ttf/.otf/.ttc font for --caption (default: a CJK font of the system)",
    )
    p.add_argument(
        "--mode",
        choices=("default", "paper"),
        default="default",
        help="meaning model: default (shipped) or paper (faithful MMM)",
    )
    p.add_argument(
        "--transparent",
        action="store_true",
        help="the face on a transparent background: .png/.webp pictures, .webm videos",
    )
    p.add_argument(
        "--face",
        "--face-model",
        dest="face",
        metavar="STYLE|FILE.json",
        help=f"face style ({faces}; default: default) or a face model file",
    )
    p.add_argument(
        "--speak",
        action="store_true",
        help="the mouth says TEXT through the clip (videos only; mouth shapes A I U E O "
        "from the words' pronunciation)",
    )
    p.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="with --speak: say it over S seconds, to end with a voice clip (default: a "
        "natural speaking rate)",
    )
    p.add_argument(
        "--progress",
        action="store_true",
        help="show a progress bar for videos even when not on a terminal",
    )
    p.add_argument(
        "--supersample",
        type=int,
        default=2,
        choices=(1, 2, 3, 4),
        help="render at N times the size, then downscale (default 2)",
    )
    add_synthesis_flags(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from streamer.animation import Target
    from streamer.face.caption import Caption
    from streamer.face.model import load_face
    from streamer.face.video import (
        IMAGE_SUFFIXES,
        VIDEO_FORMATS,
        ClipSpec,
        clip_states,
        video_format,
        write_clip,
        write_still,
    )

    if (args.text is None) == (args.au is None):
        raise ConfigError("give either TEXT or --au")
    suffix = args.output.suffix.lower()
    still = suffix in IMAGE_SUFFIXES
    _check_speech(args, still)
    fmt = None if still else video_format(args.output, args.transparent)
    fps = args.fps if args.fps is not None else (fmt and fmt.default_fps) or DEFAULT_FPS
    model = load_face(args.face)
    if args.font is not None and not args.caption:
        raise ConfigError("--font is the caption's font: add --caption")
    if args.caption and args.text is None:
        raise ConfigError("--caption draws TEXT; --au has no words to draw")
    spec = ClipSpec(
        size=args.size,
        fps=fps,
        labels=args.labels,
        supersample=args.supersample,
        transparent=args.transparent,
        caption=Caption.of(args.text, args.font) if args.caption else None,
    )
    if args.au is not None:
        target = Target.make(parse_au_spec(args.au))
        summary = "AUs " + " ".join(f"{k}={v:.2f}" for k, v in target.au.items() if v > 0)
    else:
        target, summary = _target_for_text(args)
    if still:
        write_still(target.au, args.output, spec, emotions=target.emotions, model=model)
        print(f"wrote {args.output} ({spec.size[0]}x{spec.size[1]}; {summary})", file=sys.stderr)
        return 0
    assert fmt is not None and suffix in VIDEO_FORMATS
    spoken = args.text if args.speak else None
    states = clip_states(target, spec.fps, speak=spoken, duration=args.duration)
    with _progress_bar(len(states), args.progress, sys.stderr) as bar:
        frames = write_clip(states, args.output, spec, model=model, progress=bar.update)
    said = "; spoken" if spoken is not None else ""
    print(
        f"wrote {args.output} ({frames} frames at {spec.fps:g} fps, "
        f"{frames / spec.fps:.2f} s, {fmt.label}; {summary}{said})",
        file=sys.stderr,
    )
    return 0


def _check_speech(args: argparse.Namespace, still: bool) -> None:
    """--speak / --duration make sense together, for a video of a text (before any model
    or file is touched)."""
    from streamer.animation.speech import check_duration

    if args.duration is not None and not args.speak:
        raise ConfigError("--duration is the length of a spoken line: add --speak")
    if not args.speak:
        return
    if args.au is not None:
        raise ConfigError("--speak says TEXT; --au has no words to say")
    if still:
        raise ConfigError(f"{args.output}: a picture cannot speak; --speak needs a video "
                          "(.mp4, .webm or .gif)")
    check_duration(args.duration)


def _progress_bar(total: int, forced: bool, stream: TextIO) -> Any:
    """tqdm on a terminal (or with --progress); otherwise a bar that draws nothing."""
    from tqdm import tqdm

    show = forced or stream.isatty()
    return tqdm(total=total, unit="frame", file=stream, disable=not show, leave=False)


def _target_for_text(args: argparse.Namespace) -> tuple[Any, str]:
    from streamer.animation import Target
    from streamer.cli.au_cmd import explain_empty
    from streamer.expression.params import params_from_args
    from streamer.pipeline import load_pipeline

    if not args.text.strip():
        raise InputError("TEXT is empty")
    pipeline = load_pipeline(mode=args.mode, params=params_from_args(args))
    expr = pipeline.analyse(args.text)
    if expr.empty and not args.speak:
        raise InputError(explain_empty(expr))  # the same verdict and words as `kansei au`
    # Spoken, a line without an impression word is still said, with a calm face, as `kansei
    # serve` says it.
    words = ", ".join(expr.words) or "no impression word understood"
    mix = " ".join(
        f"{e} {expr.emotions.get(e, 0.0) * 100:.0f}%"
        for e in EMOTIONS
        if expr.emotions.get(e, 0.0) > 0
    )
    if expr.unknown:
        words += f"; unknown: {', '.join(expr.unknown)}"
    return Target.from_expression(expr), f"{words}; {mix or 'neutral'}"
