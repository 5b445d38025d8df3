"""Command-line flags for the synthesis parameters, shared by ``kansei au`` and ``emotions``.

Usage::

    from streamer.expression.params import add_synthesis_flags, params_from_args
    add_synthesis_flags(parser)
    ...
    params = params_from_args(args)   # SynthesisParams; ConfigError on nonsense
"""

from __future__ import annotations

import argparse

from streamer.errors import ConfigError
from streamer.expression.synthesis import REMOVAL_RULES, SynthesisParams

__all__ = ["add_synthesis_flags", "params_from_args"]

_DEFAULTS = SynthesisParams()


def add_synthesis_flags(parser: argparse.ArgumentParser) -> None:
    """Add ``--k``, ``--alpha``, ``--removal`` and ``--epsilon`` (defaults: the paper's)."""
    group = parser.add_argument_group("expression synthesis (paper §3.2)")
    group.add_argument(
        "--k",
        type=float,
        default=None,
        metavar="K",
        help=f"sensation volume k of eq. 17, > 0 (default {_DEFAULTS.k:g})",
    )
    group.add_argument(
        "--alpha",
        type=float,
        default=None,
        metavar="ALPHA",
        help=f"log base alpha of eq. 17, > 1 (default {_DEFAULTS.alpha:g})",
    )
    group.add_argument(
        "--removal",
        choices=REMOVAL_RULES,
        default=None,
        help="weak-emotion removal, eq. 9-10: mean = drop emotions below the mean share "
        "(100/6 %%), none = keep all, fixed = drop below --epsilon "
        f"(default {_DEFAULTS.removal})",
    )
    group.add_argument(
        "--epsilon",
        type=float,
        default=None,
        metavar="PERCENT",
        help="threshold in percent for --removal fixed (implies it)",
    )


def params_from_args(
    args: argparse.Namespace, base: SynthesisParams | None = None
) -> SynthesisParams:
    """Build :class:`SynthesisParams` from the flags of :func:`add_synthesis_flags`."""
    params = base or SynthesisParams()
    k = getattr(args, "k", None)
    alpha = getattr(args, "alpha", None)
    removal = getattr(args, "removal", None)
    epsilon = getattr(args, "epsilon", None)
    if epsilon is not None and removal is None:
        removal = "fixed"
    if epsilon is not None and removal != "fixed":
        raise ConfigError(f"--epsilon only applies to --removal fixed (not {removal})")
    changes: dict[str, object] = {}
    if k is not None:
        changes["k"] = k
    if alpha is not None:
        changes["alpha"] = alpha
    if removal is not None:
        changes["removal"] = removal
        changes["epsilon"] = epsilon
    return params.with_changes(**changes) if changes else params
