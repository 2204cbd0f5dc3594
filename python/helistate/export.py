"""The estimate over time, for a user's own tools: Parquet (pandas, Polars, DuckDB), CSV, or
MCAP (Foxglove, PlotJuggler).

One schema, :data:`TABLES`, names every column once with its unit; ``docs/EXPORT.md`` is
written from it (``python -m helistate.export``) and the tests check the two agree. Five
tables:

* ``estimate``: one row per IMU sample of the attitude run: attitude (quaternion, Euler
  angles), gyro bias, position, velocity and accelerometer bias (NaN before the first fix),
  each with its 1σ, and the time the covariances describe (the fusion horizon);
* ``aiding``: one row per aiding sample of every sensor: its innovation, the innovation's 1σ,
  NIS, and the gate's decision;
* ``resets``: every reset, with its reason;
* ``reference_attitude``, ``reference_position``: the autopilot's estimate and the truth (for
  simulator logs and runs), at their own rates, ``source`` saying which;
* ``closed_loop`` (a simulated closed-loop run only): controls, command, NEES and the errors
  at the fusion horizon.

A folder receives ``<table>.parquet`` or ``<table>.csv`` per table; a ``.mcap`` file one
channel per table (per aiding sensor and reference source, JSON-encoded with its JSON schema).
:data:`SCHEMA_VERSION` is in each file's metadata; it changes when a column changes meaning or
goes away (an added column does not change it).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from helistate import rotations
from helistate._arrays import FloatArray
from helistate.estimate import AIDING_DOF, Estimate
from helistate.io.flightlog import Reference

SCHEMA_VERSION = 1
FORMATS = ("parquet", "csv", "mcap")
#: Rows per Parquet row group and per CSV write: the writer's memory, whatever the log's length.
ROWS_PER_GROUP = 65_536


@dataclass(frozen=True)
class Column:
    """One exported column: its name, unit and meaning."""

    name: str
    unit: str
    meaning: str


def _xyz(prefix: str, unit: str, meaning: str, axes: str = "xyz") -> list[Column]:
    return [Column(f"{prefix}_{a}", unit, f"{meaning}, {a}") for a in axes]


_NED = ("north", "east", "down")


def _attitude(meaning: str = "attitude quaternion body FRD → NED") -> list[Column]:
    """The quaternion and its 3-2-1 Euler angles."""
    return [
        *[Column(f"q_{c}", "1", f"{meaning}, {c}") for c in "xyzw"],
        *[Column(f"{a}_deg", "deg", f"3-2-1 Euler angle, {a}") for a in ("roll", "pitch", "yaw")],
    ]


#: Every table's columns, in order.
TABLES: dict[str, list[Column]] = {
    "estimate": [
        Column("t", "s", "time of the IMU sample"),
        *_attitude(),
        *_xyz("attitude_sigma", "deg", "1σ of the attitude error about body"),
        *_xyz("gyro_bias", "rad/s", "gyro bias, body"),
        *_xyz("gyro_bias_sigma", "rad/s", "1σ of the gyro bias, body"),
        *[Column(f"{a}_m", "m", f"position about the first fix, {a}") for a in _NED],
        *[Column(f"{a}_sigma_m", "m", f"1σ of the position, {a}") for a in _NED],
        *[Column(f"v_{a}_m_s", "m/s", f"velocity, {a}") for a in _NED],
        *[Column(f"v_{a}_sigma_m_s", "m/s", f"1σ of the velocity, {a}") for a in _NED],
        *_xyz("accel_bias", "m/s²", "accelerometer bias, body"),
        Column("covariance_t", "s", "time the σ of this row describe (the fusion horizon)"),
    ],
    "aiding": [
        Column("t", "s", "time of validity of the sample"),
        Column("sensor", "", "inclinometer, compass, gps, gps_velocity or baro"),
        Column(
            "status", "", "accepted, rejected, singular, not_initialised, reset, too_old, not_used"
        ),
        Column("nis", "1", "normalised innovation squared (χ², dof = the sensor's components)"),
        *[
            Column(f"innovation_{k}", "rad, m or m/s", f"innovation, component {k}")
            for k in range(3)
        ],
        *[
            Column(f"innovation_sigma_{k}", "rad, m or m/s", f"1σ of the innovation, component {k}")
            for k in range(3)
        ],
    ],
    "resets": [
        Column("t", "s", "time of validity of the reset"),
        Column("kind", "", "why (gps_rejected, compass_rejected, inclinometer_rejected, …)"),
    ],
    "reference_attitude": [
        Column("t", "s", "time of the reference's sample"),
        Column("source", "", "autopilot or truth"),
        *_attitude(),
    ],
    "reference_position": [
        Column("t", "s", "time of the reference's sample"),
        Column("source", "", "autopilot or truth"),
        *[Column(f"{a}_m", "m", f"position about that estimator's origin, {a}") for a in _NED],
    ],
    "closed_loop": [
        Column("t", "s", "time of the IMU sample (a simulated closed-loop run)"),
        *[
            Column(f"control_{c}_rad", "rad", f"control, {c}")
            for c in ("collective", "longitudinal_cyclic", "lateral_cyclic", "tail")
        ],
        *[
            Column(f"command_{a}_deg", "deg", f"shaped command, {a}")
            for a in ("roll", "pitch", "yaw")
        ],
        Column("command_height_m", "m", "shaped command, height"),
        Column("nees_attitude", "1", "attitude filter NEES (6 dof) at the fusion horizon"),
        Column("nees_position", "1", "position filter NEES (6 dof) at the fusion horizon"),
        Column("error_attitude_deg", "deg", "attitude error angle at the fusion horizon"),
        Column("error_position_m", "m", "position error at the fusion horizon"),
    ],
}

_STATUS = ("rejected", "accepted", "singular", "not_initialised", "reset", "too_old", "not_used")
_SENSORS = tuple(AIDING_DOF)


def _nan(n: int, k: int = 3) -> FloatArray:
    return np.full((n, k), np.nan)


def estimate_table(
    attitude: Estimate, position: Estimate | None = None
) -> dict[str, np.ndarray[Any, Any]]:
    """The ``estimate`` table of an attitude run and, where different (a replay's position
    run, which starts at the first fix), the run whose position and velocity it gets on the
    rows they share."""
    pos = position if position is not None else attitude
    t = attitude.t
    n = len(t)
    p, p_sigma, v, v_sigma, b = (_nan(n) for _ in range(5))
    if pos.position is not None:
        rows = np.searchsorted(t, pos.t)
        ok = (rows < n) & (t[np.minimum(rows, n - 1)] == pos.t)
        for out, src in (
            (p, pos.position),
            (p_sigma, pos.position_sigma),
            (v, pos.velocity),
            (v_sigma, pos.velocity_sigma),
            (b, pos.accel_bias),
        ):
            if src is not None:
                out[rows[ok]] = src[ok]
    euler = np.degrees(attitude.euler)
    values = [
        t,
        *attitude.quaternion.T,
        *euler.T,
        *np.degrees(attitude.attitude_sigma).T,
        *attitude.gyro_bias.T,
        *attitude.gyro_bias_sigma.T,
        *p.T,
        *p_sigma.T,
        *v.T,
        *v_sigma.T,
        *b.T,
        attitude.covariance_t,
    ]
    names = [c.name for c in TABLES["estimate"]]
    return dict(zip(names, values, strict=True))


def aiding_table(est: Estimate) -> dict[str, np.ndarray[Any, Any]]:
    """The ``aiding`` table: every sensor's samples, in time order."""
    parts: list[dict[str, np.ndarray[Any, Any]]] = []
    for sensor in _SENSORS:
        r = getattr(est, sensor)
        m = len(r.t)
        if m == 0:
            continue
        innovation, sigma = _nan(m), _nan(m)
        i = r.innovation.reshape(m, -1)
        s = r.innovation_sigma.reshape(m, -1)
        innovation[:, : i.shape[1]] = i
        sigma[:, : s.shape[1]] = s
        part: dict[str, np.ndarray[Any, Any]] = {
            "t": r.t,
            "sensor": np.full(m, sensor, dtype=object),
            "status": np.array([_STATUS[k] for k in r.status], dtype=object),
            "nis": r.nis,
        }
        part |= {f"innovation_{k}": innovation[:, k] for k in range(3)}
        part |= {f"innovation_sigma_{k}": sigma[:, k] for k in range(3)}
        parts.append(part)
    names = [c.name for c in TABLES["aiding"]]
    if not parts:
        return aiding_table_empty()
    joined = {k: np.concatenate([p[k] for p in parts]) for k in names}
    order = np.argsort(joined["t"], kind="stable")
    return {k: v[order] for k, v in joined.items()}


def resets_table(est: Estimate) -> dict[str, np.ndarray[Any, Any]]:
    """The ``resets`` table."""
    return {"t": est.resets.t, "kind": np.array(est.resets.kind, dtype=object)}


def reference_tables(
    references: dict[str, Reference | None],
) -> tuple[dict[str, np.ndarray[Any, Any]], dict[str, np.ndarray[Any, Any]]]:
    """The ``reference_attitude`` and ``reference_position`` tables of ``{"autopilot": …,
    "truth": …}`` (absent ones left out)."""
    att: list[dict[str, np.ndarray[Any, Any]]] = []
    pos: list[dict[str, np.ndarray[Any, Any]]] = []
    for source, ref in references.items():
        if ref is None:
            continue
        n = len(ref.attitude_t)
        euler = np.degrees(rotations.to_euler(ref.quaternion)) if n else np.zeros((0, 3))
        names = [c.name for c in TABLES["reference_attitude"]]
        values = [ref.attitude_t, np.full(n, source, dtype=object), *ref.quaternion.T, *euler.T]
        att.append(dict(zip(names, values, strict=True)))
        if ref.position_t is not None and ref.position is not None:
            m = len(ref.position_t)
            names = [c.name for c in TABLES["reference_position"]]
            values = [ref.position_t, np.full(m, source, dtype=object), *ref.position.T]
            pos.append(dict(zip(names, values, strict=True)))

    def join(parts: list[dict[str, np.ndarray[Any, Any]]], table: str) -> dict[str, Any]:
        names = [c.name for c in TABLES[table]]
        if not parts:
            return {k: np.zeros(0, dtype=object if k == "source" else float) for k in names}
        return {k: np.concatenate([p[k] for p in parts]) for k in names}

    return join(att, "reference_attitude"), join(pos, "reference_position")


def tables(
    attitude: Estimate,
    position: Estimate | None = None,
    references: dict[str, Reference | None] | None = None,
) -> dict[str, dict[str, np.ndarray[Any, Any]]]:
    """Every table of :data:`TABLES` for a run: ``attitude`` (and ``position``, see
    :func:`estimate_table`) and the references beside it."""
    events = position if position is not None else attitude
    ref_att, ref_pos = reference_tables(references or {})
    return {
        "estimate": estimate_table(attitude, position),
        "aiding": aiding_table(events),
        "resets": resets_table(events),
        "reference_attitude": ref_att,
        "reference_position": ref_pos,
    }


def simulation_tables(result: Any) -> dict[str, dict[str, np.ndarray[Any, Any]]]:
    """The tables of a closed-loop run (:class:`helistate.simulate.SimResult`): ``estimate``
    from the filters' output (the gyro bias, accelerometer bias and horizon time, which the
    run does not keep, NaN), ``resets``, the truth as the reference, and ``closed_loop``:
    controls, command, NEES and the errors at the fusion horizon."""
    r = result
    n = len(r.t)
    est = r.estimate
    nan = _nan(n)
    values = [
        r.t,
        *est.quaternion.T,
        *np.degrees(rotations.to_euler(est.quaternion)).T,
        *np.degrees(r.sigma[:, 0:3]).T,
        *nan.T,
        *nan.T,
        *est.position.T,
        *r.sigma[:, 3:6].T,
        *est.velocity.T,
        *r.sigma[:, 6:9].T,
        *nan.T,
        np.full(n, np.nan),
    ]
    estimate = dict(zip([c.name for c in TABLES["estimate"]], values, strict=True))
    truth = Reference(r.t, r.truth.quaternion, r.t, r.truth.position, name="simulator")
    ref_att, ref_pos = reference_tables({"truth": truth})
    loop = [
        r.t,
        *r.controls.T,
        *np.degrees(r.command[:, 0:3]).T,
        r.command[:, 3],
        *r.nees.T,
        np.degrees(r.fusion_error[:, 0]),
        r.fusion_error[:, 1],
    ]
    return {
        "estimate": estimate,
        "aiding": aiding_table_empty(),
        "resets": {"t": r.resets.t, "kind": np.array(r.resets.kind, dtype=object)},
        "reference_attitude": ref_att,
        "reference_position": ref_pos,
        "closed_loop": dict(zip([c.name for c in TABLES["closed_loop"]], loop, strict=True)),
    }


def aiding_table_empty() -> dict[str, np.ndarray[Any, Any]]:
    """An ``aiding`` table without rows (a closed-loop run keeps no per-sample innovations)."""
    return {
        c.name: np.zeros(0, dtype=object if c.name in ("sensor", "status") else float)
        for c in TABLES["aiding"]
    }


def export(
    data: dict[str, dict[str, np.ndarray[Any, Any]]],
    target: str | os.PathLike[str],
    fmt: str | None = None,
    metadata: dict[str, str] | None = None,
) -> list[Path]:
    """Writes ``data`` (:func:`tables`) to ``target``: a folder of Parquet or CSV files, or an
    MCAP file (``fmt`` from the target's extension when not given: ``.mcap`` is MCAP, else
    Parquet). Each file is written under a temporary name and renamed, so an interrupted
    export leaves no half-written file. Returns the files written."""
    target = Path(target)
    fmt = fmt or ("mcap" if target.suffix == ".mcap" else "parquet")
    if fmt not in FORMATS:
        raise ValueError(f"format: {fmt!r} is not one of {', '.join(FORMATS)}")
    meta = {"helistate_export_schema": str(SCHEMA_VERSION), **(metadata or {})}
    if fmt == "mcap":
        _write_mcap(data, target, meta)
        return [target]
    target.mkdir(parents=True, exist_ok=True)
    written = []
    for name, columns in data.items():
        path = target / f"{name}.{fmt}"
        partial = path.with_name(f".{path.name}.partial")
        if fmt == "parquet":
            _write_parquet(columns, partial, meta)
        else:
            _write_csv(columns, partial)
        os.replace(partial, path)
        written.append(path)
    return written


def _arrow_table(columns: dict[str, np.ndarray[Any, Any]], meta: dict[str, str]) -> Any:
    import pyarrow as pa

    arrays = {
        k: pa.array(v, type=pa.string()) if v.dtype == object else pa.array(v)
        for k, v in columns.items()
    }
    return pa.table(arrays).replace_schema_metadata(meta)


def _write_parquet(
    columns: dict[str, np.ndarray[Any, Any]], path: Path, meta: dict[str, str]
) -> None:
    import pyarrow.parquet as pq

    pq.write_table(_arrow_table(columns, meta), path, row_group_size=ROWS_PER_GROUP)


def _write_csv(columns: dict[str, np.ndarray[Any, Any]], path: Path) -> None:
    import pyarrow.csv as pacsv

    pacsv.write_csv(_arrow_table(columns, {}), path)


def _json_value(v: Any) -> Any:
    if isinstance(v, float | np.floating):
        f = float(v)
        return f if math.isfinite(f) else None
    return v.item() if isinstance(v, np.generic) else v


def _rows(columns: dict[str, np.ndarray[Any, Any]]) -> Iterator[dict[str, Any]]:
    names = list(columns)
    for values in zip(*(columns[k] for k in names), strict=True):
        yield {k: _json_value(v) for k, v in zip(names, values, strict=True)}


def _json_schema(table: str) -> dict[str, Any]:
    props: dict[str, Any] = {}
    for c in TABLES[table]:
        kind: Any = "string" if c.unit == "" else ["number", "null"]
        props[c.name] = {
            "type": kind,
            "description": f"{c.meaning} [{c.unit}]" if c.unit else c.meaning,
        }
    return {"type": "object", "title": f"helistate.{table}", "properties": props}


def _write_mcap(
    data: dict[str, dict[str, np.ndarray[Any, Any]]], path: Path, meta: dict[str, str]
) -> None:
    """One channel per table — per sensor for ``aiding``, per source for the references —
    JSON messages stamped with their ``t`` (log and publish time, ns)."""
    from mcap.writer import Writer

    partial = path.with_name(f".{path.name}.partial")
    with partial.open("wb") as f:
        w = Writer(f)
        w.start(profile="", library="helistate")
        w.add_metadata("helistate", meta)
        schemas = {
            table: w.register_schema(
                name=f"helistate.{table}",
                encoding="jsonschema",
                data=json.dumps(_json_schema(table)).encode(),
            )
            for table in data
        }
        channels: dict[str, int] = {}
        # Table by table, as the rows come: MCAP's chunk indexes let a reader merge the
        # channels in time order, so nothing is held back here.
        for table, columns in data.items():
            split = "sensor" if table == "aiding" else "source" if "source" in columns else None
            for row in _rows(columns):
                topic = f"/helistate/{table}" + (f"/{row[split]}" if split else "")
                if topic not in channels:
                    channels[topic] = w.register_channel(
                        topic=topic, message_encoding="json", schema_id=schemas[table]
                    )
                stamp = max(0, round(float(row["t"]) * 1e9)) if row["t"] is not None else 0
                payload = json.dumps(row).encode()
                w.add_message(
                    channel_id=channels[topic], log_time=stamp, publish_time=stamp, data=payload
                )
        w.finish()  # type: ignore[no-untyped-call]
    os.replace(partial, path)


def column_reference() -> str:
    """The Markdown reference of :data:`TABLES` (docs/EXPORT.md's column lists)."""
    out = [f"Schema version {SCHEMA_VERSION}.", ""]
    for table, columns in TABLES.items():
        out += [f"### `{table}`", "", "| column | unit | meaning |", "|---|---|---|"]
        out += [f"| `{c.name}` | {c.unit or '–'} | {c.meaning} |" for c in columns]
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    print(column_reference())
