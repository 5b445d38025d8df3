"""Command-line flags for the synthesis parameters, shared by ``kansei au`` and ``emotions``.

Usage::

    from streamer.expression.params import add_synthesis_flags, params_from_args
    add_synthesis_flags(parser)
    ...
    params = params_from_args(args)   # SynthesisParams; ConfigError on nonsense
"""

from __future__ import annotations

import argparse

from streamer.expression.paramspec import PARAM_SPECS
from streamer.expression.synthesis import SynthesisParams

__all__ = ["add_synthesis_flags", "params_from_args"]


def add_synthesis_flags(parser: argparse.ArgumentParser) -> None:
    """Add ``--k``, ``--alpha``, ``--removal`` and ``--epsilon`` from the parameter table
    (plain words first, the paper's terms in brackets; defaults: the paper's)."""
    group = parser.add_argument_group("how the face shows emotions (paper §3.2)")
    for spec in PARAM_SPECS:
        kwargs: dict[str, object] = {"default": None}
        if spec.choices:
            kwargs["choices"] = spec.choices
        else:
            kwargs["type"] = float
            kwargs["metavar"] = spec.key.upper()
        low = "(" if spec.exclusive_minimum else "["
        bounds = "" if spec.minimum is None else f" {low}{spec.minimum:g}, {spec.maximum:g}]"
        default = "" if spec.default is None else f"; default {spec.default:g}" \
            if isinstance(spec.default, float) else f"; default {spec.default}"
        group.add_argument(f"--{spec.key}", **kwargs,  # type: ignore[arg-type]
                           help=f"{spec.label}{bounds}: {spec.help}{default}".replace("%", "%%"))


def params_from_args(
    args: argparse.Namespace, base: SynthesisParams | None = None
) -> SynthesisParams:
    """Build :class:`SynthesisParams` from the flags of :func:`add_synthesis_flags`."""
    params = base or SynthesisParams()
    changes = {spec.key: value for spec in PARAM_SPECS
               if (value := getattr(args, spec.key, None)) is not None}
    if "removal" in changes:
        # --removal names the whole rule: its threshold is --epsilon or none, never the
        # config file's (``--removal fixed`` without ``--epsilon`` is an error).
        changes.setdefault("epsilon", None)
    return params.with_changes(**changes) if changes else params
