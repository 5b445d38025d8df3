"""Paper Fig. 11-12 (Experiment A): with and without weak-emotion removal (eq. 9-10)."""

from __future__ import annotations

from figure_grid import Cell, figure_parser, load, output_path, save_grid

CONTEXTS = ("joy merry", "sorrow dark")
RULES = (("none", "without removal"), ("mean", "with removal"))


def main() -> None:
    args = figure_parser(__doc__ or "").parse_args()
    pipeline = load(args)
    cells = [
        Cell(f'"{text}"\n{label}', pipeline.with_params(removal=rule).analyse(text))
        for text in CONTEXTS
        for rule, label in RULES
    ]
    save_grid(
        cells,
        f"Fig. 11-12  weak-emotion removal, k = 10, alpha = 18 ({args.mode} model)",
        output_path(args, "fig11_removal"),
        max(args.size, 220),
        args.scale,
    )


if __name__ == "__main__":
    main()
