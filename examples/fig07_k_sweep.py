"""Paper Fig. 7: the sensation volume k swept at α = 10 for the context "joy merry"."""

from __future__ import annotations

from figure_grid import Cell, figure_parser, load, output_path, save_grid

K_VALUES = (4, 8, 10, 12, 16, 18)
ALPHA = 10.0
CONTEXT = "joy merry"


def main() -> None:
    args = figure_parser(__doc__ or "").parse_args()
    pipeline = load(args)
    cells = [
        Cell(f"k = {k}", pipeline.with_params(k=float(k), alpha=ALPHA).analyse(CONTEXT))
        for k in K_VALUES
    ]
    save_grid(
        cells,
        f'Fig. 7  k sweep, alpha = {ALPHA:g}, "{CONTEXT}" ({args.mode} model)',
        output_path(args, "fig07_k_sweep"),
        args.size,
        args.scale,
    )


if __name__ == "__main__":
    main()
