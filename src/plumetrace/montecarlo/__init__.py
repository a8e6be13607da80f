"""Monte Carlo experiments: scenarios x planner-parameter points x seeds, on local processes or a Dask cluster.

Entry points: :func:`load_experiment` reads and validates an experiment file (``docs/montecarlo.md``);
:func:`run_experiment` runs it into an output directory; ``plumetrace montecarlo EXPERIMENT.toml --out DIR``
does both.

Output files (``DIR``):

``results.parquet``
    one row per mission (columns: :data:`plumetrace.montecarlo.schema.COLUMNS`, plus one per grid key).
``summary.md``
    per experiment point: declaration, correct- and false-declaration rates with 95 % Wilson intervals; median
    and quartiles of the error, T_F, T_T, T_D, T_total, T_D share and D0-D3 of the final search cycle; paired
    comparisons against the baseline (one-at-a-time design).
``montecarlo-outcomes.png``, ``montecarlo-<key>.png``
    the rates per point, and rates and times over every swept key.
``journal/``, ``experiment.json``, ``experiment.toml``
    the missions as they finished, the manifest, the experiment file (what resuming reads).

Modules, one job each: :mod:`~.experiment` (the file), :mod:`~.draws` (seeds and randomised worlds),
:mod:`~.worker` (one mission -> one row), :mod:`~.schema` (the columns), :mod:`~.store` (journal and results),
:mod:`~.executors` (local and Dask backends, retries), :mod:`~.stats` and :mod:`~.report` (summary, figures),
:mod:`~.run` (all of it for one output directory).
"""

from plumetrace.montecarlo.draws import Draws, mission_world
from plumetrace.montecarlo.executors import DaskBackend, LocalBackend, RunCounts, run_tasks
from plumetrace.montecarlo.experiment import Experiment, MissionKey, Point, Randomize, load_experiment
from plumetrace.montecarlo.run import RunReport, make_task, run_experiment
from plumetrace.montecarlo.stats import wilson_interval
from plumetrace.montecarlo.worker import MissionTask, run_mission

__all__ = [
    "DaskBackend",
    "Draws",
    "Experiment",
    "LocalBackend",
    "MissionKey",
    "MissionTask",
    "Point",
    "Randomize",
    "RunCounts",
    "RunReport",
    "load_experiment",
    "make_task",
    "mission_world",
    "run_experiment",
    "run_mission",
    "run_tasks",
    "wilson_interval",
]
