"""``reflow plot``: draw a diagnostics log (written by ``reflow.io.DiagnosticsLog``) to a PNG."""

from __future__ import annotations

from pathlib import Path

from .arguments import same_files

FIGURE_INCHES = (11.0, 9.0)
DPI = 100


def register(commands) -> None:
    parser = commands.add_parser(
        "plot",
        help="draw a diagnostics log (CSV) to a PNG",
        description=(
            "Draw a diagnostics log written by reflow.io.DiagnosticsLog against step: mass and its ledger, "
            "accounting error, kinetic energy, momentum, max speed and filled fraction."
        ),
    )
    parser.add_argument("csv", type=Path, help="the diagnostics log")
    parser.add_argument("-o", "--out", help="the PNG to write (default: the CSV's name with .png)")
    parser.set_defaults(run=run)


def draw(columns: dict, title: str):
    """A matplotlib Figure of the log's columns on the Agg canvas (no display, pyplot untouched)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=FIGURE_INCHES, dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    figure.suptitle(title)
    axes = figure.subplots(3, 2, sharex=True)
    (mass, error), (energy, momentum), (speed, filled) = axes
    step = columns["step"]
    style = {"marker": "o"} if step.size == 1 else {}  # a single point draws no line
    ledger = (
        columns["mass"][0]
        + (columns["injected"] - columns["injected"][0])
        - (columns["removed"] - columns["removed"][0])
    )
    mass.plot(step, columns["mass"], label="total", **style)
    mass.plot(step, ledger, "--", label="mass0 + injected − removed", **style)
    mass.legend()
    error.axhline(0.0, color="0.6", linewidth=0.8)
    error.plot(step, columns["accounting_error"], **style)
    energy.plot(step, columns["kinetic_energy"], **style)
    momentum.plot(step, columns["momentum_x"], label="x", **style)
    momentum.plot(step, columns["momentum_y"], label="y", **style)
    if "momentum_z" in columns:  # a 3D log
        momentum.plot(step, columns["momentum_z"], label="z", **style)
    momentum.legend()
    speed.plot(step, columns["max_speed"], **style)
    filled.plot(step, columns["filled_fraction"], **style)
    titles = ("mass", "accounting error", "kinetic energy", "momentum", "max speed", "filled fraction")
    for ax, name in zip(axes.flat, titles):
        ax.set_title(name)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("step")
    return figure


def run(args) -> int:
    from ..io.atomic import atomic_write, check_output_file
    from ..io.diagnostics import DiagnosticsLog

    if args.csv.is_dir():
        raise ValueError(f"csv = {str(args.csv)!r} is not allowed: it is a folder; give a diagnostics .csv file")
    out = args.csv.with_suffix(".png") if args.out is None else Path(args.out)
    if out.suffix.lower() != ".png":  # before the log is read; an empty --out said as typed
        shown = str(out) if args.out is None else args.out
        raise ValueError(f"out = {shown!r} is not allowed: expected a .png file")
    try:
        columns = DiagnosticsLog.read(args.csv)  # first: a file that is no log is said to be none
    except OSError as error:
        raise ValueError(f"cannot read {args.csv}: {error.strerror or error}") from None
    same_files({"csv": args.csv, "out": out})
    check_output_file("out", out, ".png", what="PNG")
    figure = draw(columns, args.csv.name)
    with atomic_write(out) as file:  # a write that fails even so (a full disk): the command's exit 1
        figure.savefig(file, format="png")
    step = columns["step"]
    print(f"wrote {out}: {step.size} records, steps {step.min()} to {step.max()}")
    return 0
