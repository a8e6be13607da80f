"""Mission logs: the column schema and Parquet/CSV I/O.

A simulated run writes one row per 9 Hz sensor tick. Columns (units in brackets):

========================  =====================================================================
``t``                     mission time [s]
``phase``                 ``transit`` (Mission A to the AMP start), ``amp``, ``return`` (Mission A after hand-back)
``true_north/east``       true vehicle position [m, N-E]
``north``, ``east``       navigated position, what the planner sees [m, N-E]
``heading``               true compass heading [deg]
``speed``                 speed through water [m/s]
``altitude``              altitude above the bottom [m]
``conc``                  fluorometer sample [sensor units]
``detect``                the sample counts as a detection for the planner (above threshold, navigated
                          position inside the OpArea) [bool]
``current_north/east``    true water velocity at the vehicle [m/s]
``flow_north/east``       the planner's averaged flow estimate, empty before the first one [m/s]
``behavior``              behavior of the latest command (protocol v1 names)
``control``               ``amp`` or ``mission_a``
``cmd_heading``           latest commanded heading [deg]
``declared_north/east``   declared source, empty until the declaration [m, N-E]
``n_filaments``           live plume filaments
========================  =====================================================================

Parquet files carry the run's metadata (scenario, seed, OpArea, true source) as JSON under the key
``plumetrace``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

#: Column name -> Arrow type of a simulated run's log.
SIM_COLUMNS: dict[str, pa.DataType] = {
    "t": pa.float64(),
    "phase": pa.string(),
    "true_north": pa.float64(),
    "true_east": pa.float64(),
    "north": pa.float64(),
    "east": pa.float64(),
    "heading": pa.float64(),
    "speed": pa.float64(),
    "altitude": pa.float64(),
    "conc": pa.float64(),
    "detect": pa.bool_(),
    "current_north": pa.float64(),
    "current_east": pa.float64(),
    "flow_north": pa.float64(),
    "flow_east": pa.float64(),
    "behavior": pa.string(),
    "control": pa.string(),
    "cmd_heading": pa.float64(),
    "declared_north": pa.float64(),
    "declared_east": pa.float64(),
    "n_filaments": pa.int64(),
}

METADATA_KEY = b"plumetrace"


def to_table(columns: dict[str, Any], metadata: dict[str, Any] | None = None) -> pa.Table:
    """Build the log table from column arrays (NaN in float columns becomes null)."""
    arrays = []
    for name, typ in SIM_COLUMNS.items():
        values = columns[name]
        if pa.types.is_floating(typ):
            arr = np.asarray(values, dtype=np.float64)
            arrays.append(pa.array(arr, type=typ, mask=np.isnan(arr)))
        else:
            arrays.append(pa.array(values, type=typ))
    table = pa.Table.from_arrays(arrays, names=list(SIM_COLUMNS))
    if metadata is not None:
        table = table.replace_schema_metadata({METADATA_KEY: json.dumps(metadata).encode()})
    return table


def write_log(table: pa.Table, path: str | Path) -> Path:
    """Write a log as Parquet (``.parquet``) or CSV (``.csv``), atomically (write then rename)."""
    p = Path(path)
    tmp = p.with_name(p.name + ".partial")
    if p.suffix.lower() == ".csv":
        pacsv.write_csv(table, tmp)
    else:
        pq.write_table(table, tmp)
    tmp.replace(p)
    return p


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The run metadata stored in a plumetrace Parquet log (empty for other files)."""
    schema = pq.read_schema(path)
    raw = (schema.metadata or {}).get(METADATA_KEY)
    return json.loads(raw) if raw else {}
