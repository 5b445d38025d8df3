"""Paper Fig. 9: the log base α swept at k = 10 for the context "joy merry"."""

from __future__ import annotations

from figure_grid import Cell, figure_parser, load, output_path, save_grid

ALPHA_VALUES = (4, 8, 10, 12, 16, 32)
K = 10.0
CONTEXT = "joy merry"


def main() -> None:
    args = figure_parser(__doc__ or "").parse_args()
    pipeline = load(args)
    cells = [
        Cell(f"alpha = {a}", pipeline.with_params(k=K, alpha=float(a)).analyse(CONTEXT))
        for a in ALPHA_VALUES
    ]
    save_grid(
        cells,
        f'Fig. 9  alpha sweep, k = {K:g}, "{CONTEXT}" ({args.mode} model)',
        output_path(args, "fig09_alpha_sweep"),
        args.size,
        args.scale,
    )


if __name__ == "__main__":
    main()
