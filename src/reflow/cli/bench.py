"""``reflow bench``: the thesis's Table 1 on this GPU, a full-domain case, and the variants."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..bench.measure import FILL_SECONDS, FILL_TARGET, VARIANTS
from ..io.atomic import atomic_write, check_output_file
from .arguments import int_in, non_negative_float, same_files, scene_size


def register(commands) -> None:
    parser = commands.add_parser(
        "bench",
        help="benchmark: the thesis's two-source experiment and a full domain, per size and variant",
        description="Measure steps/s (wall clock), GPU ms per pass (timer queries), cells/s, bytes moved per "
        "cell-step and the achieved bandwidth as a fraction of a copy measured in the same run.",
    )
    parser.add_argument(
        "--sizes",
        type=scene_size,
        nargs="+",
        metavar="WxH[xD]",
        help="grid sizes (default: Table 1's and 2048², 4096², 8192²; with --3d 64³, 128³, 256³, 512³)",
    )
    parser.add_argument("--3d", dest="three_d", action="store_true", help="3D grids of voxels (the default sizes)")
    parser.add_argument(
        "--steps",
        type=int_in(1, 10**9),
        default=200,
        help="steps a timed batch; batches repeat for at least 0.5 s (default 200)",
    )
    parser.add_argument(
        "--fill-seconds",
        type=non_negative_float,
        default=FILL_SECONDS,
        metavar="S",
        help=f"thesis case: step the sources until {FILL_TARGET * 100:g}%% of the cells hold mass, or for at most "
        f"S seconds a size, before timing (default {FILL_SECONDS:g})",
    )
    parser.add_argument(
        "--case", choices=("thesis", "full", "both"), default="both", help="which experiment (default: both)"
    )
    parser.add_argument(
        "--variants",
        nargs="*",
        choices=tuple(VARIANTS),
        metavar="NAME",
        help=f"run these variants (no name: every variant; default: only the default): {', '.join(VARIANTS)}",
    )
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of a table")
    parser.add_argument("--markdown", metavar="FILE", help="also write a Markdown table (for BENCHMARKS.md)")
    parser.add_argument("--plot", metavar="FILE.png", help="also plot cells/s against cells")
    parser.add_argument(
        "--compare", metavar="OLD.json", help="print speed-ups over an earlier --json run of the same renderer"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


def run(args) -> int:
    from tqdm import tqdm

    from ..bench import CASES
    from ..bench import run as bench
    from ..bench.measure import DEFAULT_SIZES, DEFAULT_SIZES_3D, jobs
    from ..bench.report import compare, markdown, plot, table

    sizes = list(dict.fromkeys(args.sizes)) if args.sizes else (DEFAULT_SIZES_3D if args.three_d else DEFAULT_SIZES)
    if args.three_d and any(len(size) != 3 for size in sizes):
        bad = next("x".join(map(str, size)) for size in sizes if len(size) != 3)
        raise ValueError(f"sizes = {bad} is not allowed with --3d: give WxHxD")
    old = _earlier_run(args.compare) if args.compare else None
    if old is not None:
        from ..gpu import gpu_info

        renderer = gpu_info()["renderer"]
        if old["device"]["renderer"] != renderer:
            raise ValueError(
                f"compare = {args.compare!r} is not allowed: it was measured on {old['device']['renderer']!r}, "
                f"this run would be on {renderer!r}, and figures of different renderers do not compare"
            )
    for name, path, suffix in (("markdown", args.markdown, None), ("plot", args.plot, ".png")):
        if path is not None:
            check_output_file(name, path, suffix)
    same_files({"compare": args.compare, "markdown": args.markdown, "plot": args.plot})
    cases = CASES if args.case == "both" else (args.case,)
    variants = ("default",) if args.variants is None else tuple(dict.fromkeys(args.variants or VARIANTS))
    total = len(jobs(sizes, cases, variants))
    if not total:
        raise ValueError(
            f"variants = {' '.join(variants)} is not allowed with --case {args.case} at "
            f"{' '.join('x'.join(map(str, size)) for size in sizes)}: nothing would run (the fused, streamed, "
            "blocked and thesis-fragment pipelines are 2D only, and thesis-fragment runs only the full case)"
        )
    with tqdm(total=total, desc="reflow bench", unit="run", disable=True if args.quiet else None) as bar:
        report = bench(sizes, args.steps, cases, variants, progress=bar.update, fill_seconds=args.fill_seconds)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(table(report))
    if args.markdown:
        with atomic_write(args.markdown) as file:
            file.write(markdown(report).encode("utf-8"))
    if args.plot:
        plot(report, args.plot)
    if old is not None:  # beside the JSON, not inside it
        print(compare(report, old), file=sys.stderr if args.json else sys.stdout)
    return 0


def _earlier_run(path: str) -> dict:
    """The report of an earlier ``--json`` run, checked before anything is measured."""
    try:
        old = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"compare = {path!r} is not allowed: not a readable bench JSON ({error})") from None
    results = old.get("results") if isinstance(old, dict) else None
    keys = ("case", "variant", "width", "height", "steps_per_second")
    if (
        not isinstance(old.get("device") if isinstance(old, dict) else None, dict)
        or "renderer" not in old["device"]
        or not isinstance(results, list)
        or not all(
            isinstance(r, dict) and all(k in r for k in keys) and _positive(r["steps_per_second"]) for r in results
        )
    ):
        raise ValueError(f"compare = {path!r} is not allowed: not the JSON of `reflow bench --json`")
    return old


def _positive(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and 0 < value < float("inf")
