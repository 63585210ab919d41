"""The benchmark's results as a terminal table, Markdown, a PNG plot, and comparisons
that refuse to mix renderers."""

from __future__ import annotations

from .measure import THESIS_TABLE1, TIMED_SECONDS, sides_of

COLUMNS = (
    ("case", "{}"),
    ("variant", "{}"),
    ("size", "{}"),
    ("steps/s", "{:.1f}"),
    ("GPU ms/step", "{:.3f}"),
    ("Mcells/s", "{:.1f}"),
    ("B/cell-step", "{}"),
    ("GB/s", "{:.1f}"),
    ("of copy", "{:.0%}"),
    ("host eff.", "{:.0%}"),
)
#: Marks a GPU time that exceeds the wall clock's time a step (Result.gpu_time_above_wall).
ABOVE_WALL = " (!)"
ABOVE_WALL_NOTE = (
    f"{ABOVE_WALL.strip()} GPU time above the wall clock's time a step: not the GPU's own time "
    "(the driver's timer queries or the per-pass synchronisation overstate it); steps/s and GB/s are by the wall clock"
)


def _row(r: dict) -> list[str]:
    values = (
        r["case"],
        r["variant"],
        "x".join(str(side) for side in (r["width"], r["height"], r["depth"]) if side),
        r["steps_per_second"],
        r["gpu_ms_per_step"],
        r["cells_per_second"] / 1e6,
        r["bytes_per_cell_step"],
        r["achieved_gbps"],
        r["bandwidth_fraction"],
        r["host_efficiency"],
    )
    cells = [fmt.format(v) for (_, fmt), v in zip(COLUMNS, values)]
    if r["gpu_time_above_wall"]:
        cells[4] += ABOVE_WALL
    return cells


def header(report: dict) -> str:
    d = report["device"]
    software = " (software rendering)" if d["software"] else ""
    return (
        f"renderer: {d['renderer']}{software}\nvendor: {d['vendor']}\nOpenGL: {d['version']}\n"
        f"copy bandwidth: {report['copy_gbps']:.1f} GB/s (vec4 copy of {report['copy_bytes'] / 2**20:.0f} MiB)\n"
        f"GPU times by: {report['gpu_timer']}"
    )


def table(report: dict) -> str:
    rows = [[name for name, _ in COLUMNS]] + [_row(r) for r in report["results"]]
    widths = [max(len(row[i]) for row in rows) for i in range(len(COLUMNS))]
    lines = ["  ".join(cell.rjust(w) for cell, w in zip(row, widths)) for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    skipped = (
        f"\nskipped (too large for this device): {', '.join(report['skipped_runs'])}" if report["skipped_runs"] else ""
    )
    return header(report) + "\n\n" + "\n".join(lines + _notes(report)) + skipped


def _notes(report: dict) -> list[str]:
    return [ABOVE_WALL_NOTE] if any(r["gpu_time_above_wall"] for r in report["results"]) else []


def markdown(report: dict) -> str:
    d = report["device"]
    lines = [
        (
            f"Device: **{d['renderer']}** ({d['vendor']}, OpenGL {d['version']}); copy bandwidth "
            f"{report['copy_gbps']:.1f} GB/s; batches of {report['steps']} steps timed, repeated for at least "
            f"{TIMED_SECONDS} s a run."
        ),
        "",
        "| " + " | ".join(name for name, _ in COLUMNS) + " | thesis (UHD 620) ms reint. + sim. |",
        "|" + "---|" * (len(COLUMNS) + 1),
    ]
    for r in report["results"]:
        thesis = THESIS_TABLE1.get((r["width"], r["height"])) if r["case"] == "thesis" and not r["depth"] else None
        ref = f"{thesis[1]:.3f} + {thesis[2]:.3f} ({thesis[0]} fps)" if thesis else ""
        lines.append("| " + " | ".join(_row(r)) + f" | {ref} |")
    notes = _notes(report)
    if report["skipped_runs"]:
        notes.append(f"Skipped (too large for this device): {', '.join(report['skipped_runs'])}.")
    return "\n".join(lines + ([""] + notes if notes else [])) + "\n"


def plot(report: dict, path) -> None:
    """Cells/s against cells, one line a (case, variant); written atomically."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ..io.atomic import atomic_write

    figure = Figure(figsize=(8, 5), dpi=120)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    series: dict[tuple[str, str], list[tuple[int, float]]] = {}
    for r in report["results"]:
        series.setdefault((r["case"], r["variant"]), []).append((r["cells"], r["cells_per_second"]))
    colours = matplotlib.colormaps["tab20"].colors  # 20, so that the whole variant matrix stays apart
    markers = "os^D"  # and past 20 series another marker
    for i, ((case, variant), points) in enumerate(sorted(series.items())):
        points.sort()
        axes.plot(
            [p[0] for p in points],
            [p[1] for p in points],
            marker=markers[i // len(colours) % len(markers)],
            color=colours[i % len(colours)],
            label=f"{case} / {variant}",
        )
    axes.set_xscale("log")
    axes.set_yscale("log")
    axes.set_xlabel("cells")
    axes.set_ylabel("cells per second")
    axes.set_title(f"reflow bench on {report['device']['renderer']}")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend()
    figure.tight_layout()
    with atomic_write(path) as file:
        figure.savefig(file, format="png")


def compare(new: dict, old: dict) -> str:
    """Speed-up of ``new`` over ``old`` for the runs both have; refuses different renderers."""
    if new["device"]["renderer"] != old["device"]["renderer"]:
        raise ValueError(
            f"compare = {old['device']['renderer']!r} is not allowed: figures from different renderers "
            f"({new['device']['renderer']!r} here) do not compare; rerun both on one device"
        )
    before = {_run_key(r): r for r in old["results"]}
    lines = []
    for r in new["results"]:
        if _run_key(r) in before:
            ratio = r["steps_per_second"] / before[_run_key(r)]["steps_per_second"]
            lines.append(f"{r['case']:>6} {r['variant']:>12} {'x'.join(map(str, sides_of(r)))}: {ratio:.2f}x")
    return "\n".join(lines) or "no run in common"


def _run_key(result: dict) -> tuple:
    return result["case"], result["variant"], sides_of(result)
