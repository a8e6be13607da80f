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

Finished missions are never thrown away silently:

- a journal part with a line that cannot be read (not UTF-8, not JSON, not a row of the results schema) is
  moved to ``journal/damaged/`` as it is, after its readable rows have been written to a new part; the
  missions of its unreadable lines run again;
- an unreadable or missing ``experiment.json`` beside a journal is refused with the recovery step; with
  ``force`` it is rebuilt for the experiment being run, after the journal's rows of that experiment have been
  checked (their identity and draws must be the ones this experiment gives);
- the same experiment under another name is refused (``force``: it continues under the new name); a changed
  number of missions (more seeds, more grid values) is an extension and is said so; ``force`` over a
  different experiment says how many finished missions it deletes.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import pyarrow.parquet as pq

from plumetrace import __version__
from plumetrace.errors import ConfigError, shown
from plumetrace.montecarlo.draws import mission_world
from plumetrace.montecarlo.experiment import FORMAT, Experiment
from plumetrace.montecarlo.schema import row_problem, to_table
from plumetrace.montecarlo.worker import MissionTask, base_row

MANIFEST = "experiment.json"
EXPERIMENT_COPY = "experiment.toml"
JOURNAL = "journal"
RESULTS = "results.parquet"
SUMMARY = "summary.md"
LOCK = ".lock"
#: Journal parts with unreadable lines are moved here (inside ``journal/``), unchanged.
DAMAGED = "damaged"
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


def _warn(text: str) -> None:
    print(f"plumetrace montecarlo: warning: {text}", file=sys.stderr)


@dataclass
class Journal:
    """What the journal's parts hold: every readable row (the last row of a mission wins) and the damage."""

    rows: dict[str, dict[str, Any]] = field(default_factory=dict)
    owner: dict[str, Path] = field(default_factory=dict)
    """mission_id -> the part holding its winning row."""
    damaged: dict[Path, str] = field(default_factory=dict)
    """part -> what is wrong with it (its first unreadable line)."""


def read_journal(journal: Path, grid_keys: tuple[str, ...]) -> Journal:
    """Read every ``part-*.jsonl`` of ``journal``; never raises for what the files hold."""
    found = Journal()
    for part in sorted(journal.glob("part-*.jsonl"), key=_part_number):
        try:
            data = part.read_bytes()
        except OSError as exc:
            found.damaged[part] = f"cannot be read ({exc.strerror or exc})"
            continue
        for i, raw in enumerate(data.split(b"\n"), start=1):
            if not raw.strip():
                continue
            try:
                row = json.loads(raw.decode("utf-8"))
                problem = row_problem(row, grid_keys)
            except UnicodeDecodeError:
                problem = "not UTF-8"
            except (ValueError, RecursionError):
                problem = "not JSON"
            if problem is not None:
                found.damaged.setdefault(part, f"line {i}: {problem}")
                continue
            found.rows[row["mission_id"]] = row
            found.owner[row["mission_id"]] = part
    return found


def _read_manifest(path: Path) -> tuple[dict[str, Any] | None, str]:
    """The manifest as a dict with a string ``fingerprint`` and ``experiment.name``, or None and why not."""
    if not path.is_file():
        return None, "missing"
    try:
        held = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        return None, f"cannot be read: {exc.strerror or exc}"
    except (ValueError, RecursionError) as exc:
        return None, f"not JSON: {shown(str(exc), 80)}"
    ok = (
        isinstance(held, dict)
        and isinstance(held.get("fingerprint"), str)
        and isinstance(held.get("experiment"), dict)
        and isinstance(held["experiment"].get("name"), str)
    )
    return (held, "") if ok else (None, "not a plumetrace experiment manifest")


def _check_rows(experiment: Experiment, rows: dict[str, dict[str, Any]]) -> tuple[int, str | None]:
    """How many ``rows`` are missions of ``experiment``, and the first of them whose identity or draws differ."""
    keys = {k.mission_id: k for k in experiment.missions()}
    matched = 0
    for mission_id, row in rows.items():
        key = keys.get(mission_id)
        if key is None:
            continue
        scenario, draws = mission_world(experiment, key)
        expected = base_row(MissionTask(key, scenario, draws, experiment.success_radius_m, experiment.success_frame))
        differ = [c for c, v in expected.items() if row.get(c) != v]
        if differ:
            return matched, f"mission {mission_id} ({key.point.label}, seed {key.seed}) has another {differ[0]}"
        matched += 1
    return matched, None


def _missions(n: int) -> str:
    return f"{n} finished mission{'' if n == 1 else 's'}"


def _without_manifest(out: Path, experiment: Experiment, force: bool, why: str) -> tuple[str, str | None]:
    """The decision for a directory whose ``experiment.json`` is missing or unreadable (``why``)."""
    journal = read_journal(out / JOURNAL, experiment.grid_keys)
    n = len(journal.rows)
    missing = why == "missing"
    where = f"has no {MANIFEST}" if missing else f"has an unreadable {MANIFEST} ({why})"
    if not n and not journal.damaged:  # nothing finished that could be lost
        if force:
            return "replace", None
        if missing:
            what = ", ".join(_foreign_files(out)[:5]) or f"no {MANIFEST}"
            raise ConfigError(
                "--out",
                str(out),
                f"holds files that are not a Monte Carlo experiment ({what}); choose another directory or use --force",
            )
        raise ConfigError("--out", str(out), f"{where} and no finished missions; use --force to replace it")
    matched, mismatch = _check_rows(experiment, journal.rows)
    if mismatch is not None or matched == 0:
        why_not = mismatch or f"none of its {_missions(n)} is a mission of this experiment"
        raise ConfigError(
            "--out",
            str(out),
            f"{where}, and its journal is not this experiment's ({why_not}); to keep those missions run their own "
            f"experiment file with --force, or move {out / JOURNAL} away to start this experiment there",
        )
    if not force:
        raise ConfigError(
            "--out",
            str(out),
            f"{where}, but its journal holds {_missions(n)} ({matched} checked against this experiment); run "
            f"again with --force to rebuild {MANIFEST} from the journal and keep them, or delete {out} to start over",
        )
    return "rebuild", (
        f"{MANIFEST} in {out} {'was missing' if missing else f'was unreadable ({why})'}; rebuilt it for "
        f"{shown(experiment.name)}, keeping the journal's {_missions(n)} ({matched} of this experiment, their "
        "draws checked)"
    )


def check_out_dir(out: Path, experiment: Experiment, force: bool) -> tuple[str, str | None]:
    """Decide what to do with ``out`` without touching it, and what to say about it.

    The action is ``"new"``, ``"resume"``, ``"rebuild"`` (resume, writing a new manifest) or ``"replace"``;
    the note, when not None, is a warning to print. Raises :class:`ConfigError` (key ``--out``) for a path
    that is not a directory, a directory that holds a different experiment, the same experiment under another
    name or unknown files (unless ``force``), and for a damaged manifest (see the module docstring).
    """
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", str(out), "exists and is not a directory")
    if not out.exists() or not any(p.name != LOCK for p in out.iterdir()):
        return "new", None
    held, why = _read_manifest(out / MANIFEST)
    if held is None:
        return _without_manifest(out, experiment, force, why)
    name = held["experiment"]["name"]
    described = held["experiment"].get("missions")
    if held["fingerprint"] != experiment.fingerprint():
        if not force:
            raise ConfigError(
                "--out",
                str(out),
                f"holds a different experiment ({shown(name)}: other scenarios, randomisation, success radius or "
                "grid keys); choose another directory or use --force to replace it",
            )
        n = len(read_journal(out / JOURNAL, experiment.grid_keys).rows)
        return "replace", f"replacing experiment {shown(name)} in {out}: its {_missions(n)} are deleted (--force)"
    if name != experiment.name:
        if not force:
            raise ConfigError(
                "--out",
                str(out),
                f"holds the experiment {shown(name)}, not {shown(experiment.name)}: they define the same missions, so "
                f"its finished missions would count for {shown(experiment.name)}; keep name = {shown(name)} to go on "
                f"with it or extend it, choose another directory, or use --force to go on under the new name",
            )
        return (
            "resume",
            f"{out} holds {shown(name)}; it goes on as {shown(experiment.name)}, keeping its missions (--force)",
        )
    n_new = len(experiment.missions())
    if isinstance(described, int) and described != n_new:
        return "resume", (
            f"{out} held {shown(experiment.name)} with {described} missions; this experiment file defines {n_new}: "
            "the finished missions are kept and only the missing ones run"
        )
    return "resume", None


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
        """Every readable journal row by mission_id (the last row of a mission wins)."""
        journal = read_journal(self.journal, self.experiment.grid_keys)
        for part, problem in journal.damaged.items():
            self.warnings.append(f"{part}: {problem}; its unreadable lines were skipped")
        return journal.rows

    def quarantine(self) -> list[str]:
        """Move every damaged part to ``journal/damaged/`` after writing its readable rows to a new part (rows
        that a later part replaces are not copied); return what was done, one sentence per part."""
        journal = read_journal(self.journal, self.experiment.grid_keys)
        done = []
        for part, problem in journal.damaged.items():
            keep = [row for m, row in journal.rows.items() if journal.owner[m] == part]
            if keep:
                self.append(keep)
            target = self.journal / DAMAGED / part.name
            try:
                target.parent.mkdir(exist_ok=True)
                n = 1
                while target.exists():
                    target, n = target.with_name(f"{part.name}.{n}"), n + 1
                os.replace(part, target)
            except OSError as exc:
                done.append(
                    f"{part} is damaged ({problem}) and could not be moved aside ({exc}); its unreadable "
                    "lines are skipped"
                )
                continue
            done.append(
                f"{part} is damaged ({problem}); moved to {target}. Its {len(keep)} readable missions are kept, "
                "the missions of its unreadable lines run again"
            )
        return done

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
    """Prepare ``out`` for ``experiment`` (new, resumed, rebuilt or, with ``force``, replaced) and hold it locked."""
    check_out_dir(out, experiment, force)  # refuse before touching anything
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        action, note = check_out_dir(out, experiment, force)  # again, now that no one else can write
        if note is not None:
            _warn(note)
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
            held = (_read_manifest(manifest)[0] or {}).get("plumetrace_version")
            if held != __version__:
                _warn(
                    f"{out} was started by plumetrace {shown(held)}, this is {__version__}; its finished missions "
                    "are kept as they are"
                )
        store = ResultStore(out, experiment)
        for text in store.quarantine():
            _warn(text)
        doc = {
            "format": FORMAT,
            "fingerprint": experiment.fingerprint(),
            "plumetrace_version": __version__,
            "experiment": experiment.description(),
        }
        atomic_write(manifest, (json.dumps(doc, indent=2) + "\n").encode("utf-8"))
        if experiment.text:
            atomic_write(out / EXPERIMENT_COPY, experiment.text.encode("utf-8"))
        yield store
    finally:
        if lock is not None:
            lock.close()
