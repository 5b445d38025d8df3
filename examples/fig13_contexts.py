"""Paper Fig. 13-16 (Experiment B): four contexts at k = 10, α = 18, mean removal."""

from __future__ import annotations

from figure_grid import Cell, figure_parser, load, output_path, save_grid

CONTEXTS = ("joy merry", "cheerful exciting", "sorrow dark", "serious quiet")


def main() -> None:
    args = figure_parser(__doc__ or "").parse_args()
    pipeline = load(args)
    cells = [Cell(f'"{text}"', pipeline.analyse(text)) for text in CONTEXTS]
    save_grid(
        cells,
        f"Fig. 13-16  Experiment B, k = 10, alpha = 18 ({args.mode} model)",
        output_path(args, "fig13_contexts"),
        max(args.size, 220),
        args.scale,
    )


if __name__ == "__main__":
    main()
