"""The output directory: a journal written as missions finish, consolidated into ``results.parquet``.

Layout of ``DIR``::

    experiment.json      the manifest: format, fingerprint, the experiment's description, plumetrace version
    experiment.toml      the experiment file as given
    journal/part-*.jsonl finished missions, one JSON object per line; each part is written to a temporary
                         file, flushed, fsynced and renamed into place, so a part is either whole or absent
    results.parquet      one row per mission of the experiment, in result order (rewritten atomically)
    summary.md, montecarlo-*.png

A mission is finished when the journal holds a row with its ``mission_id``; a run in the same ``DIR`` skips it.
If the journal holds several rows of one mission (only after ``retry_errors``), the last one counts. A
directory that holds a different experiment (another fingerprint), or files that are not an experiment, is
refused unless ``force``; a lock file refuses a second run writing to the same directory at the same time.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import pyarrow.parquet as pq

from plumetrace import __version__
from plumetrace.errors import ConfigError
from plumetrace.montecarlo.experiment import FORMAT, Experiment
from plumetrace.montecarlo.schema import to_table

MANIFEST = "experiment.json"
EXPERIMENT_COPY = "experiment.toml"
JOURNAL = "journal"
RESULTS = "results.parquet"
SUMMARY = "summary.md"
LOCK = ".lock"
FIGURE_GLOB = "montecarlo-*.png"
#: The files and directories this module owns in DIR (``--force`` removes these and nothing else).
OWNED = (MANIFEST, EXPERIMENT_COPY, JOURNAL, RESULTS, SUMMARY, LOCK)


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):  # not every platform can open a directory
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, fsync it and rename it into place."""
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _foreign_files(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir() if p.name not in OWNED and not p.match(FIGURE_GLOB))


def check_out_dir(out: Path, experiment: Experiment, force: bool) -> str:
    """Decide what to do with ``out`` without touching it: ``"new"``, ``"resume"`` or ``"replace"``.

    Raises :class:`ConfigError` (key ``--out``) for a path that is not a directory, a directory that holds a
    different experiment or unknown files (unless ``force``).
    """
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", str(out), "exists and is not a directory")
    if not out.exists() or not any(p.name != LOCK for p in out.iterdir()):
        return "new"
    manifest = out / MANIFEST
    if not manifest.is_file():
        if force:
            return "replace"
        what = ", ".join(_foreign_files(out)[:5]) or f"no {MANIFEST}"
        raise ConfigError(
            "--out",
            str(out),
            f"holds files that are not a Monte Carlo experiment ({what}); choose another directory or use --force",
        )
    try:
        held = json.loads(manifest.read_text(encoding="utf-8"))
        fingerprint, name = held["fingerprint"], held["experiment"]["name"]
    except (OSError, ValueError, KeyError, TypeError):
        if force:
            return "replace"
        raise ConfigError("--out", str(out), f"has an unreadable {MANIFEST}; use --force to replace it") from None
    if fingerprint == experiment.fingerprint():
        return "resume"
    if force:
        return "replace"
    raise ConfigError(
        "--out",
        str(out),
        f"holds a different experiment ({name!r}: other scenarios, randomisation, success radius or grid keys); "
        "choose another directory or use --force to replace it",
    )


class ResultStore:
    """The journal and results of one experiment in one directory; open it with :func:`open_store`."""

    def __init__(self, out: Path, experiment: Experiment) -> None:
        self.out = out
        self.experiment = experiment
        self.journal = out / JOURNAL
        self._next_part = 1 + max((_part_number(p) for p in self.journal.glob("part-*.jsonl")), default=0)
        self.warnings: list[str] = []

    # -- the journal ----------------------------------------------------------------------------------------
    def append(self, rows: list[dict[str, Any]]) -> Path:
        """Record finished missions durably: one new journal part, written atomically."""
        path = self.journal / f"part-{self._next_part:08d}.jsonl"
        self._next_part += 1
        text = "".join(json.dumps(_finite(row), separators=(",", ":"), allow_nan=False) + "\n" for row in rows)
        atomic_write(path, text.encode("utf-8"))
        return path

    def rows(self) -> dict[str, dict[str, Any]]:
        """Every journal row by mission_id (the last row of a mission wins)."""
        out: dict[str, dict[str, Any]] = {}
        for part in sorted(self.journal.glob("part-*.jsonl"), key=_part_number):
            for i, line in enumerate(part.read_text(encoding="utf-8").splitlines(), start=1):
                try:
                    row = json.loads(line)
                    out[row["mission_id"]] = row
                except (ValueError, KeyError, TypeError):
                    self.warnings.append(f"{part}:{i}: unreadable journal line skipped")
        return out

    # -- consolidation ------------------------------------------------------------------------------------------
    def consolidate(self) -> tuple[Path, list[dict[str, Any]]]:
        """Write ``results.parquet``: one row per mission of the experiment that has finished, in result order."""
        journal = self.rows()
        order = [k.mission_id for k in self.experiment.missions()]
        rows = [journal[m] for m in order if m in journal]
        extra = len(journal) - len(rows)
        if extra:
            self.warnings.append(
                f"{extra} journal rows belong to missions that are no longer in the experiment; "
                f"they stay in {self.journal} but not in {RESULTS}"
            )
        table = to_table(rows, self.experiment.grid_keys)
        path = self.out / RESULTS
        tmp = path.with_name(f".{path.name}.tmp")
        pq.write_table(table, tmp)
        with tmp.open("rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        _fsync_dir(self.out)
        return path, rows


def _finite(row: dict[str, Any]) -> dict[str, Any]:
    """The row with non-finite floats as None (JSON has no NaN; the Parquet column is then null)."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}


def _part_number(path: Path) -> int:
    try:
        return int(path.stem.removeprefix("part-"))
    except ValueError:
        return 0


def _lock(out: Path) -> IO[str] | None:
    """Hold an exclusive lock on ``out/.lock`` (POSIX); None where locking is not available."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        return None
    fh = (out / LOCK).open("a", encoding="utf-8")
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise ConfigError(
            "--out", str(out), "another 'plumetrace montecarlo' run is writing to this directory"
        ) from None
    return fh


@contextlib.contextmanager
def open_store(out: Path, experiment: Experiment, force: bool = False) -> Iterator[ResultStore]:
    """Prepare ``out`` for ``experiment`` (new, resumed or, with ``force``, replaced) and hold it locked."""
    action = check_out_dir(out, experiment, force)  # refuse before touching anything
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        action = check_out_dir(out, experiment, force)  # again, now that no one else can write
        if action == "replace":
            for name in (MANIFEST, EXPERIMENT_COPY, RESULTS, SUMMARY):
                (out / name).unlink(missing_ok=True)
            shutil.rmtree(out / JOURNAL, ignore_errors=True)
            for fig in out.glob(FIGURE_GLOB):
                fig.unlink()
        (out / JOURNAL).mkdir(exist_ok=True)
        for tmp in (out / JOURNAL).glob(".*.tmp"):  # a part that a killed run did not finish
            tmp.unlink()
        manifest = out / MANIFEST
        if action == "resume":
            held = json.loads(manifest.read_text(encoding="utf-8")).get("plumetrace_version")
            if held != __version__:
                print(
                    f"plumetrace montecarlo: warning: {out} was started by plumetrace {held}, this is "
                    f"{__version__}; its finished missions are kept as they are",
                    file=sys.stderr,
                )
        doc = {
            "format": FORMAT,
            "fingerprint": experiment.fingerprint(),
            "plumetrace_version": __version__,
            "experiment": experiment.description(),
        }
        atomic_write(manifest, (json.dumps(doc, indent=2) + "\n").encode("utf-8"))
        if experiment.text:
            atomic_write(out / EXPERIMENT_COPY, experiment.text.encode("utf-8"))
        yield ResultStore(out, experiment)
    finally:
        if lock is not None:
            lock.close()
