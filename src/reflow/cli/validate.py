"""``reflow validate``: run the physical validation cases, plot them against their references."""

from __future__ import annotations

from pathlib import Path

DEFAULT_OUT = Path("validation")


def register(commands) -> None:
    from ..validate import CASES, SIZES

    parser = commands.add_parser(
        "validate",
        help="run the physical validation cases against known answers, with plots",
        description=(
            "Run validation cases headless: each writes FOLDER/CASE.png comparing reflow with its reference "
            "and prints a line of figures. Exits 1 when a case misses a tolerance, 2 on bad arguments. "
            f"Cases: {', '.join(CASES)} (default: all). See docs/validation.md."
        ),
    )
    parser.add_argument("cases", nargs="*", metavar="case", help=f"cases to run: {', '.join(CASES)} (default: all)")
    parser.add_argument(
        "--size",
        choices=SIZES,
        default="full",
        help="small: the test suite's sizes (seconds); full (the default): the documented figures (minutes on llvmpipe); "
        "large: four times the column, for a GPU (hours on llvmpipe)",
    )
    parser.add_argument(
        "--out", default=str(DEFAULT_OUT), metavar="FOLDER", help=f"where the plots go (default: {DEFAULT_OUT}/)"
    )
    parser.set_defaults(run=run)


def run(args) -> int:
    from ..io.atomic import unwritable_folder
    from ..validate import CASES, case

    if not args.out.strip():
        raise ValueError(f"out = {args.out!r} is not allowed: give a folder for the plots")
    out = Path(args.out)
    names = list(dict.fromkeys(args.cases)) or list(CASES)  # a case named twice runs once
    modules = [case(name) for name in names]  # an unknown name stops here, before anything runs
    try:  # made before the cases run, so that a folder that cannot be is a bad argument (exit 2)
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        what = "it is a file" if out.is_file() else "a file is in its way"
        raise ValueError(f"out = '{out}' is not allowed: {what}; give a folder for the plots") from None
    except OSError as error:
        raise ValueError(f"out = '{out}' is not allowed: the folder cannot be made ({error.strerror})") from None
    if problem := unwritable_folder(out):
        raise ValueError(f"out = '{out}' is not allowed: {problem}")
    for name in names:  # before any case runs
        if (out / f"{name}.png").is_dir():
            raise ValueError(f"out = '{out}' is not allowed: its {name}.png, where the {name} plot goes, is a folder")
    missed = []
    for name, module in zip(names, modules):
        result = module.run(args.size)
        path = result.write_plot(out / f"{name}.png")
        print(result.line(), flush=True)
        print(f"  {path} ({result.device})", flush=True)
        if not result.passed:
            missed.append(name)
    if missed:
        print(f"missed a tolerance: {', '.join(missed)}")
        return 1
    return 0
