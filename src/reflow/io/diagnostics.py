"""A CSV log of a simulation's diagnostics that checks the mass ledger at every record.

Each record costs a GPU reduction and a small read-back, so callers record every N
steps, between calls to :meth:`Simulation.step`, never inside it.
"""

from __future__ import annotations

import csv
import math
import os
import sys
import warnings
from pathlib import Path
from typing import Self

import numpy as np

from ..sim.checks import fail, integer, number
from ..sim.clock import MAX_STEPS
from .atomic import checked_path, commit, discard, named_as, temporary_beside
from .series import stops_short

COLUMNS = (
    "step",
    "time",
    "mass",
    "injected",
    "removed",
    "accounting_error",
    "kinetic_energy",
    "momentum_x",
    "momentum_y",
    "max_speed",
    "filled_fraction",
)
#: The columns of a 3D simulation's log: also ``momentum_z``.
COLUMNS_3D = (*COLUMNS[: COLUMNS.index("momentum_y") + 1], "momentum_z", *COLUMNS[COLUMNS.index("momentum_y") + 1 :])
#: Floor of the mass scale, so that an empty box still has a (tiny) tolerance.
TINY_MASS = sys.float_info.min
#: The columns that a resumed log's row and the simulation resumed at its step agree on (sums of
#: one state, in any order: to SAME_RUN_TOLERANCE), unless the log is another run's.
SAME_RUN_COLUMNS = ("time", "mass", "injected", "removed", "kinetic_energy", "max_speed", "filled_fraction")
SAME_RUN_TOLERANCE = 1e-5


def mass_summary(d: dict, mass0: float) -> str:
    """A run summary's account of mass from diagnostics ``d``: the mass, what was injected and
    removed, and the accounting error ``mass - (mass0 + injected - removed)``, absolute and as a
    fraction of the mass. ``mass0``: the mass before anything was injected or removed
    (:func:`ledger_origin`)."""
    mass = d["mass"]
    error = mass - (mass0 + d["injected"] - d["removed"])
    relative = abs(error) / mass if mass > 0 else 0.0
    return (
        f"mass {mass:.6g}, injected {d['injected']:.6g}, removed {d['removed']:.6g}, "
        f"accounting error {error:.2e} ({relative:.1e} of the mass)"
    )


def ledger_origin(sim) -> float:
    """The mass of ``sim`` less what its sources injected and plus what its sinks removed: what the
    ledger counts from (a resumed run's counts are kept in its checkpoint)."""
    return sim.total_mass() - sim.injected_mass() + sim.removed_mass()


class MassDriftWarning(UserWarning):
    """The mass no longer equals ``mass0 + injected - removed`` within the log's tolerance."""


class DiagnosticsLog:
    """Appends one CSV row of ``sim.diagnostics()`` per :meth:`record` to ``path`` (columns
    :data:`COLUMNS`, or :data:`COLUMNS_3D` for a 3D simulation, header first) and checks the
    mass ledger.

    The first record fixes the baseline: ``accounting_error = mass - (mass0 + injected - removed)``
    with ``injected`` and ``removed`` counted from their values at that record. The first time
    ``|accounting_error| > tolerance * max(|mass|, |mass0|)``, one :class:`MassDriftWarning`
    names the step, and :attr:`drift_started_at` keeps it.

    With ``resume_at`` (a run resumed from a checkpoint at that step), the rows of an existing
    log at ``path`` before that step are kept ahead of the new ones, and its first row stays
    the baseline, so that the accounting error is that of the whole run; with ``dimensions``
    (2 or 3) too, a log of the other dimension is refused at once rather than at the first record.

    Use as a context manager. Rows go to a hidden temporary file beside ``path``, flushed one
    by one, which replaces ``path`` when the block exits, also by an exception, so that a
    crashed run keeps what it recorded; a log with no record, or whose write failed, leaves
    the previous file in place. After a hard crash (the process killed) the rows are in
    ``.<name>-*.partial`` beside ``path``."""

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        tolerance: float = 1e-5,
        resume_at: int | None = None,
        dimensions: int | None = None,
    ):
        self.path = checked_path("path", path)
        self.tolerance = number("tolerance", tolerance)
        if self.tolerance <= 0:
            raise fail("tolerance", tolerance, "must be > 0 (the accounting error allowed, relative to the mass)")
        #: The earlier log's header and rows before ``resume_at``, written ahead of the new rows.
        self._earlier: tuple[list[str], list[list[str]]] | None = None
        self._earlier_at_resume: dict[str, str] | None = (
            None  # its row of step resume_at, for the first new one to match
        )
        if resume_at is not None:
            resume_at = integer("resume_at", resume_at, 0, MAX_STEPS)
        self._resume_at = resume_at
        if resume_at is not None and self.path.is_file():
            earlier = self.read(self.path)  # checked: a damaged log is refused, not overwritten
            with open(self.path, newline="", encoding="utf-8") as file:
                header, *rows = list(csv.reader(file))
            kept = [row for row, step in zip(rows, earlier["step"]) if step < resume_at]
            self._earlier = (header, kept)
            self._earlier_at_resume = next(
                (dict(zip(header, row)) for row, step in zip(rows, earlier["step"]) if step == resume_at), None
            )
            if dimensions is not None:  # known now: refused before a run, not at its first record
                dimensions = integer("dimensions", dimensions, 2, 3)
                self._check_resumed(COLUMNS if dimensions == 2 else COLUMNS_3D, f"{dimensions}D simulation")
        #: Rows written so far.
        self.records = 0
        #: Step of the first record whose accounting error exceeded the tolerance, or None.
        self.drift_started_at: int | None = None
        self._baseline: tuple[float, float, float] | None = None  # mass, injected, removed at the first record
        self._last_balanced_at: int | None = None
        self._file = None
        self._writer = None
        self._temporary: Path | None = None
        self._write_failed = False
        self._columns: tuple[str, ...] | None = None  # fixed by the first record's simulation

    def __enter__(self) -> Self:
        handle, self._temporary = temporary_beside(self.path)
        self._file = os.fdopen(handle, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file, lineterminator="\n")
        return self

    def _check_resumed(self, columns: tuple[str, ...], what: str) -> None:
        """Refuse ``what``, whose log has ``columns``, where the log resumed has others."""
        if self._earlier is not None and self._earlier[0] != list(columns):
            dims = 3 if self._earlier[0] == list(COLUMNS_3D) else 2
            raise ValueError(
                f"{what} is not allowed: the log resumed at {self.path} records a {dims}D simulation "
                "(it is kept as it is)"
            )

    def _check_same_run(self, d: dict) -> None:
        """Refuse to continue a log whose row at ``resume_at`` is another run's: its earlier rows would
        be spliced to this run's, and its ledger would count from another start. Checked where the
        first new record is of that step, before a resumed run's first step (:func:`reflow.scene.run.run`
        records then when a row is due): a later step's would need the steps between to round alike."""
        earlier = self._earlier_at_resume
        if earlier is None or int(d["step"]) != self._resume_at:
            return
        for column in SAME_RUN_COLUMNS:
            if not math.isclose(float(earlier[column]), d[column], rel_tol=SAME_RUN_TOLERANCE, abs_tol=TINY_MASS):
                raise ValueError(
                    f"the log {self.path} is another run's: at step {d['step']} it records {column} "
                    f"{float(earlier[column]):.9g}, the simulation resumed has {d[column]:.9g}; it is kept as it "
                    f"is: move it away, or log to another file, to start a log at step {self._resume_at}"
                )

    def stops_short(self, every: int) -> bool:
        """Whether the earlier rows that a resumed log keeps stop short of ``resume_at``: the rows of a
        run that never stopped between are missing (a run interrupted before the checkpoint's step,
        or one killed, whose rows are in ``.<name>-*.partial``); ``every``: the resumed run's steps
        between rows (:func:`~reflow.io.series.stops_short`)."""
        if self._earlier is None:
            return False
        steps = [int(row[0]) for row in self._earlier[1]]  # the step is the first column
        return stops_short(steps, self._resume_at, every, inclusive=False)

    def killed_rows(self) -> list[Path]:
        """Where there is no log at ``path``, the hidden ``.<name>-*.partial`` files beside it: the rows
        of runs killed before they could put them there (newest last)."""
        if self.path.exists():
            return []
        own = None if self._temporary is None else self._temporary.name
        left = [p for p in self.path.parent.glob(f".{self.path.name}-*.partial") if p.name != own]
        return sorted(left, key=lambda p: p.stat().st_mtime)

    def _write(self, row) -> None:
        try:
            with named_as(self.path, self._temporary):
                self._writer.writerow(row)
                self._file.flush()  # a crash keeps every row recorded so far
        except OSError:
            self._write_failed = True
            raise

    def record(self, sim) -> dict[str, float]:
        """Append a row from ``sim.diagnostics()``, check the mass ledger, and return the row."""
        if self._file is None:
            raise RuntimeError("DiagnosticsLog.record() needs an open log: use `with DiagnosticsLog(path) as log:`")
        if not callable(getattr(sim, "diagnostics", None)):
            raise TypeError(f"sim = {sim!r} is not allowed: expected a Simulation or DistributedSimulation")
        d = sim.diagnostics()
        mass, injected, removed = d["mass"], d["injected"], d["removed"]
        columns = COLUMNS if len(d["momentum"]) == 2 else COLUMNS_3D
        if self._columns is None:
            self._check_resumed(columns, f"sim = {sim!r}")
            self._check_same_run(d)
            self._write(columns)  # the header, once the simulation's dimensions are known
            self._columns = columns
            if self._earlier is not None and self._earlier[1]:
                for earlier_row in self._earlier[1]:
                    self._write(earlier_row)
                first = dict(zip(columns, self._earlier[1][0]))
                self._baseline = (float(first["mass"]), float(first["injected"]), float(first["removed"]))
        elif columns != self._columns:
            dims = 3 if self._columns == COLUMNS_3D else 2
            raise ValueError(f"sim = {sim!r} is not allowed: this log records a {dims}D simulation")
        if self._baseline is None:
            self._baseline = (mass, injected, removed)
        mass0, injected0, removed0 = self._baseline
        expected = mass0 + (injected - injected0) - (removed - removed0)
        error = mass - expected
        row = {
            "step": int(d["step"]),
            "time": float(d["time"]),
            "mass": mass,
            "injected": injected,
            "removed": removed,
            "accounting_error": error,
            "kinetic_energy": d["kinetic_energy"],
            **{f"momentum_{axis}": m for axis, m in zip("xyz", d["momentum"])},
            "max_speed": d["max_speed"],
            "filled_fraction": d["filled_fraction"],
        }
        # Written before the check, so the row is on disk even where warnings are made errors.
        self._write([row[column] for column in columns])
        self.records += 1
        scale = max(abs(mass), abs(mass0), TINY_MASS)
        if abs(error) <= self.tolerance * scale:  # false for NaN too, which is drift
            if self.drift_started_at is None:
                self._last_balanced_at = row["step"]
        elif self.drift_started_at is None:
            self.drift_started_at = row["step"]
            balanced = "" if self._last_balanced_at is None else f" (balanced at step {self._last_balanced_at})"
            warnings.warn(
                MassDriftWarning(
                    f"mass drift started at step {row['step']}{balanced}: mass {mass:.9g} differs from "
                    f"mass0 + injected - removed = {expected:.9g} by {error:.3e}, {abs(error) / scale:.2e} "
                    f"of the mass, beyond the tolerance {self.tolerance:g}"
                ),
                stacklevel=2,
            )
        return row

    def __exit__(self, kind, error, traceback) -> None:
        file, temporary = self._file, self._temporary
        if file is None:
            return
        self._file = self._writer = None
        committed = False
        try:
            if self.records and not self._write_failed:
                with named_as(self.path, temporary):
                    commit(file, temporary, self.path)
                committed = True
        finally:
            try:
                with named_as(self.path, temporary):
                    file.close()  # flushes, so it may fail too (a full disk)
            finally:
                if not committed:
                    discard(temporary)

    @staticmethod
    def read(path: str | os.PathLike) -> dict[str, np.ndarray]:
        """The columns of a log written by :class:`DiagnosticsLog` (2D or 3D), as numpy arrays
        (``step`` int64, the others float64). A file that is not such a log raises ValueError naming the
        file, the line and what is wrong; a missing file raises OSError."""
        path = Path(path)
        expected = " or ".join(",".join(c) for c in (COLUMNS, COLUMNS_3D))
        try:
            with open(path, newline="", encoding="utf-8") as file:
                reader = csv.reader(file)
                header = next(reader, None)
                if header is None:
                    raise ValueError(f"{path} is empty: expected a diagnostics log with the header {expected}")
                if header not in (list(COLUMNS), list(COLUMNS_3D)):
                    shown = ",".join(header)
                    shown = shown if len(shown) <= 80 else shown[:77] + "..."
                    raise ValueError(f"{path} is not a diagnostics log: its header is {shown!r}, expected {expected}")
                columns = tuple(header)
                values: dict[str, list] = {column: [] for column in columns}
                for fields in reader:
                    if not fields:
                        continue
                    where = f"{path}, line {reader.line_num}"
                    if len(fields) != len(columns):
                        raise ValueError(
                            f"{where}: {len(fields)} fields, expected {len(columns)} ({','.join(columns)})"
                        )
                    for column, text in zip(columns, fields):
                        try:
                            value = int(text) if column == "step" else float(text)
                            if column == "step" and not 0 <= value < 2**63:
                                raise ValueError
                        except ValueError:
                            kind = "an integer in [0, 2^63)" if column == "step" else "a number"
                            raise ValueError(f"{where}, column {column}: {text!r} is not {kind}") from None
                        values[column].append(value)
        except UnicodeDecodeError:
            raise ValueError(f"{path} is not a diagnostics log: it is not UTF-8 text") from None
        except csv.Error as problem:
            raise ValueError(f"{path} is not a diagnostics log: {problem}") from None
        if not values["step"]:
            raise ValueError(f"{path} holds no records: only the header")
        return {column: np.array(v, np.int64 if column == "step" else np.float64) for column, v in values.items()}
