"""Self-contained HTML reports: one file that travels (figures embedded, interactive plots
with their JavaScript inline), tables with headers, and a footer with the configuration,
the software versions and the command that rebuilds it."""

from __future__ import annotations

import base64
import html
import os
import platform
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from helistate import __version__
from helistate._io import atomic_text

_UNITS = {
    # Longest first: "_m_s2" and "_rad_s" before "_s".
    "_m_s2": "m/s²",
    "_rad_s": "rad/s",
    "_deg": "deg",
    "_rad": "rad",
    "_mps": "m/s",
    "_m": "m",
    "_s": "s",
    "_hz": "Hz",
    "_ns": "ns",
}
_NAMES = {
    "sensors": "raw sensors",
    "rms": "RMS",
    "nis": "NIS",
    "nees": "NEES",
    "anees": "ANEES",
    "gps": "GPS",
    "vibe": "VIBE",
    "px4": "PX4",
}


def label(key: str) -> str:
    """A metric key as a column or row heading: words, the unit suffix in brackets."""
    for suffix, unit in _UNITS.items():
        if key.endswith(suffix) and len(key) > len(suffix):
            return f"{label(key[: -len(suffix)])} [{unit}]"
    if key in _NAMES:
        return _NAMES[key]
    return " ".join(_NAMES.get(w, w) for w in key.split("_"))


def _value(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return "–" if v is None else str(v).lower()
    if isinstance(v, float | np.floating):
        return f"{v:.4g}" if np.isfinite(v) else "–"
    if isinstance(v, list | tuple):
        if all(isinstance(x, int | float) for x in v):
            return ", ".join(_value(x) for x in v)
        return f"{len(v)} items"
    return str(v)


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]], caption: str = "") -> str:
    """An HTML table with a header row; the first column is a row heading."""
    head = "".join(f'<th scope="col">{html.escape(h)}</th>' for h in headers)
    body = "\n".join(
        "<tr>"
        + "".join(
            (
                f'<th scope="row">{html.escape(c if isinstance(c, str) else _value(c))}</th>'
                if i == 0
                else f"<td>{html.escape(_value(c))}</td>"
            )
            for i, c in enumerate(row)
        )
        + "</tr>"
        for row in rows
    )
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>\n{body}\n</tbody></table>"


def _flatten(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for k, v in d.items():
        name = f"{prefix}{label(k)}"
        if isinstance(v, Mapping):
            out += _flatten(v, name + " › ")
        else:
            out.append((name, v))
    return out


def _is_matrix(d: Mapping[str, Any]) -> bool:
    """Rows that are records of scalars sharing their keys: a comparison table."""
    if len(d) < 2 or not all(isinstance(v, Mapping) and v for v in d.values()):
        return False
    keys = [tuple(v) for v in d.values()]
    return len(set(keys)) == 1 and all(_is_scalar(x) for v in d.values() for x in v.values())


def _is_scalar(x: Any) -> bool:
    """A table cell: a number, text, or a short list of numbers (e.g. an interval)."""
    if isinstance(x, list | tuple):
        return all(isinstance(y, int | float) for y in x)
    return not isinstance(x, Mapping)


def _comparison(d: Mapping[str, Mapping[str, Any]], caption: str) -> str:
    cols = list(next(iter(d.values())))
    rows = [[label(name), *(rec[c] for c in cols)] for name, rec in d.items()]
    return table(["", *(label(c) for c in cols)], rows, caption)


def metrics_tables(metrics: Mapping[str, Any], skip: Sequence[str] = ()) -> str:
    """Every metric in tables with headers: a group whose entries share their fields becomes
    one comparison table (a row per source, a column per field); others are listed as
    quantity/value; top-level scalars go into a first summary table."""
    scalars = [(label(k), v) for k, v in metrics.items() if not isinstance(v, Mapping | list)]
    parts = [table(["quantity", "value"], scalars, "Summary")] if scalars else []
    for k, v in metrics.items():
        if k in skip:
            continue
        if isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v):
            cols = list(v[0])
            parts.append(
                table([label(c) for c in cols], [[x[c] for c in cols] for x in v], label(k))
            )
        elif isinstance(v, Mapping) and _is_matrix(v):
            parts.append(_comparison(v, label(k)))
        elif isinstance(v, Mapping):
            nested = {sk: sv for sk, sv in v.items() if isinstance(sv, Mapping) and _is_matrix(sv)}
            parts += [_comparison(sv, f"{label(k)} › {label(sk)}") for sk, sv in nested.items()]
            rest = {sk: sv for sk, sv in v.items() if sk not in nested}
            if rest:
                parts.append(table(["quantity", "value"], _flatten(rest), label(k)))
    return "\n".join(parts)


def embedded_figure(path: str | os.PathLike[str], caption: str) -> str:
    """A PNG embedded in the page (base64), with its caption as alt text and below it."""
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    cap = html.escape(caption)
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{cap}">'
        f"<figcaption>{cap} ({html.escape(Path(path).name)} beside this report)</figcaption>"
        "</figure>"
    )


def section(title: str, body_html: str) -> str:
    """A headed section of already-escaped HTML."""
    return f"<section><h2>{html.escape(title)}</h2>\n{body_html}\n</section>"


def preformatted(text: str) -> str:
    """Text shown as is (e.g. a TOML file)."""
    return f"<pre>{html.escape(text)}</pre>"


def inclinometer_note(model: str, lag: float, estimator_model: str) -> str:
    """What the run's inclinometers sense and what the estimator took them for, as a section."""
    if model == "gravity":
        sensed = (
            "the paper's ideal inclinometers: they read roll and pitch themselves, even in "
            "accelerated flight. Physical ones (a pendulum, a fluid level, an accelerometer) "
            "sense the specific force; every scenario but this experiment simulates those."
        )
    else:
        sensed = (
            f"physical inclinometers: they sense the tilt of the specific force through a "
            f"{lag:g} s lag, so in a turn or a climb-out they do not read the attitude."
        )
    taken = {
        "gravity": "as the attitude's roll and pitch (the paper's model)",
        "specific_force": "as specific force, compensated with the kinematic acceleration "
        "from velocity aiding",
    }[estimator_model]
    return section(
        "Inclinometers",
        f"<p>This run simulates {html.escape(sensed)} The estimator takes their readings "
        f"{html.escape(taken)}.</p>",
    )


def warnings_html(warnings: Sequence[str]) -> str:
    """The warnings of a run, highlighted; empty when there are none."""
    if not warnings:
        return ""
    items = "".join(f"<li>{html.escape(w)}</li>" for w in warnings)
    return f'<div class="warnings"><h2>Warnings</h2><ul>{items}</ul></div>'


def versions() -> dict[str, str]:
    """The software that made a report."""
    import matplotlib

    return {
        "helistate": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "matplotlib": matplotlib.__version__,
    }


_STYLE = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222}table{border-collapse:collapse;margin:0.6em 0 1.4em}caption{text-align:left;
font-weight:600;padding:4px 0}th,td{padding:3px 10px;border-bottom:1px solid #ddd;
text-align:right;font-variant-numeric:tabular-nums}
th[scope=row],thead th:first-child{text-align:left}
thead th{border-bottom:2px solid #888}img{max-width:100%}figure{margin:1em 0}
figcaption{color:#555;font-size:0.9em}.warnings{background:#fff4e0;border-left:4px solid #e69500;
padding:0.2em 1em;margin:1em 0}footer{margin-top:3em;border-top:1px solid #aaa;color:#555;
font-size:0.9em}pre{background:#f6f6f6;padding:0.6em;overflow-x:auto}"""


def write_report(
    path: str | os.PathLike[str],
    title: str,
    body: Sequence[str],
    command: str,
    configuration: Sequence[tuple[str, str]] = (),
    head: str = "",
    warnings: Sequence[str] = (),
) -> None:
    """Writes one self-contained HTML page: ``body`` (HTML blocks, e.g. from
    :func:`section`), the ``warnings`` on top, and a footer with the command that rebuilds
    it, the software versions and each ``configuration`` text (title, text). ``head`` is
    extra markup for the page's head (e.g. an interactive plot library, inline)."""
    config = "\n".join(
        f"<details><summary>{html.escape(t)}</summary>{preformatted(text)}</details>"
        for t, text in configuration
    )
    software = ", ".join(f"{k} {v}" for k, v in versions().items())
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>{_STYLE}</style>{head}</head><body>
<h1>{html.escape(title)}</h1>
{warnings_html(warnings)}
{"".join(body)}
<footer><p>Rebuild with <code>{html.escape(command)}</code>.</p>
<p>Made by {html.escape(software)}.</p>
{config}</footer>
</body></html>
"""
    with atomic_text(path) as f:
        f.write(page)


def filter_events(
    resets: Sequence[Mapping[str, Any]],
    counters: Mapping[str, Mapping[str, int]],
    health: Mapping[str, int],
) -> str:
    """What the filters did beyond fusing, as a section: every reset with its time and
    reason, each aiding sensor's outcome counts, and the navigator's health counters
    (forced buffer releases, lost events, IMU gaps)."""
    fields = ["accepted", "rejected", "skipped", "resets", "too_old", "late"]
    parts = [
        table(
            ["sensor", *(label(f) for f in fields)],
            [[label(name), *(c[f] for f in fields)] for name, c in counters.items()],
            "Aiding outcomes",
        ),
        table(["counter", "value"], [[label(k), v] for k, v in health.items()], "Navigator health"),
    ]
    if resets:
        parts.insert(
            0,
            table(
                ["time [s]", "reason"],
                [[f"{r['t']:.3f}", label(r["kind"])] for r in resets],
                "Resets",
            ),
        )
    else:
        parts.insert(0, "<p>No resets.</p>")
    return section("What the filters did", "\n".join(parts))


_COMPARISONS = {
    "vs_autopilot": "helistate − autopilot",
    "vs_truth": "helistate − truth",
    "autopilot_vs_truth": "autopilot − truth",
}


def replay_comparison(metrics: Mapping[str, Any]) -> str:
    """One table of a replay's differences: a row per pair (helistate, autopilot, truth),
    RMS and max of roll, pitch, yaw and of the horizontal and vertical position."""
    headers = ["difference"]
    headers += [f"{a} {s} [deg]" for a in ("roll", "pitch", "yaw") for s in ("RMS", "max")]
    headers += ["horizontal RMS [m]", "vertical RMS [m]"]
    rows = []
    for key, name in _COMPARISONS.items():
        block = metrics.get(key)
        if block is None:
            continue
        att = block["attitude_deg"]
        pos = block.get("position") or {}
        rows.append(
            [
                name,
                *(att[a][s] for a in ("roll", "pitch", "yaw") for s in ("rms", "max")),
                pos.get("horizontal_rms_m"),
                pos.get("vertical_rms_m"),
            ]
        )
    read = _what_was_read(metrics)
    if not rows:
        return "<p>The log holds neither the autopilot's estimate nor a ground truth.</p>" + read
    caption = f"Differences from t = {metrics['settle_s']:g} s after the start"
    return table(headers, rows, caption) + read


def _what_was_read(metrics: Mapping[str, Any]) -> str:
    """The log's sensors, references and declination, as the replay took them."""
    items = [f"{who}: {html.escape(name)}" for who, name in metrics.get("references", {}).items()]
    imu = metrics.get("imu") or {}
    items += [f"{kind}: {html.escape(which)}" for kind, which in imu.get("sensors", {}).items()]
    if "rate_hz" in imu:
        how = "integrated records" if imu.get("integrated") else "one sample per period"
        items.append(f"IMU rate: {imu['rate_hz']:.1f} Hz ({how})")
    chosen = (metrics.get("configuration") or {}).get("chosen")
    if chosen:
        items.append(f"filters: {html.escape(str(chosen))}")
    heading = metrics.get("heading") or {}
    if "declination_deg" in heading:
        items.append(
            f"declination: {heading['declination_deg']:.2f}° "
            f"({html.escape(str(heading.get('declination_source', '')))})"
        )
    baro = metrics.get("barometer")
    if baro:
        items.append(
            f"barometer: {html.escape(baro['source'])}, {baro['fused']} of {baro['readings']}"
            f" readings fused, {baro['not_used_in_ground_effect']} left out near the ground"
            f" (delay {baro['delay_s'] * 1e3:.0f} ms: {html.escape(baro['delay_source'])})"
        )
    if not items:
        return ""
    return "<p>Read from the log:</p><ul>" + "".join(f"<li>{i}</li>" for i in items) + "</ul>"
