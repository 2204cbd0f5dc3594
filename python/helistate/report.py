"""Small self-contained HTML reports: a metrics table, figures, and how to reproduce."""

from __future__ import annotations

import html
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from helistate import __version__
from helistate._io import atomic_text


def _rows(d: dict[str, Any], prefix: str = "") -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out += _rows(v, key + ".")
        elif isinstance(v, float):
            out.append((key, f"{v:.6g}"))
        else:
            out.append((key, str(v)))
    return out


def write_report(
    path: str | os.PathLike[str],
    title: str,
    metrics: dict[str, Any],
    figures: list[str],
    command: str,
    sections: Sequence[tuple[str, str]] = (),
) -> None:
    """An HTML page with ``figures`` (file names beside it), the flattened ``metrics``, the
    command that reproduces it and extra preformatted ``sections`` (title, text), e.g. the
    scenario."""
    table = "\n".join(
        f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>" for k, v in _rows(metrics)
    )
    imgs = "\n".join(
        f'<figure><img src="{html.escape(Path(f).name)}" alt="{html.escape(f)}"></figure>'
        for f in figures
    )
    extra = "\n".join(
        f"<h2>{html.escape(title)}</h2><pre>{html.escape(text)}</pre>" for title, text in sections
    )
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto}}
td{{padding:2px 10px;border-bottom:1px solid #ddd;font-family:monospace}}
img{{max-width:100%}}</style></head><body>
<h1>{html.escape(title)}</h1>
<p>helistate {html.escape(__version__)}. Reproduce with <code>{html.escape(command)}</code>.</p>
{imgs}
<h2>Metrics</h2><table>{table}</table>
{extra}
<h2>Raw</h2><pre>{html.escape(json.dumps(metrics, indent=2, sort_keys=True))}</pre>
</body></html>
"""
    with atomic_text(path) as f:
        f.write(page)


def filter_events(
    resets: Sequence[dict[str, Any]], counters: dict[str, dict[str, int]], health: dict[str, int]
) -> tuple[str, str]:
    """A report section, (title, text), of what the filters did beyond fusing: every reset
    with its time and reason, each aiding sensor's outcome counts, and the navigator's
    health counters (forced buffer releases, lost events, IMU gaps)."""
    lines = [f"Resets: {len(resets)}"]
    lines += [f"  {r['t']:9.3f} s  {r['kind']}" for r in resets]
    lines.append("")
    lines.append(
        f"{'sensor':<14}{'accepted':>9}{'rejected':>9}{'skipped':>8}{'resets':>7}{'too old':>8}"
    )
    for name, c in counters.items():
        lines.append(
            f"{name:<14}{c['accepted']:>9}{c['rejected']:>9}{c['skipped']:>8}"
            f"{c['resets']:>7}{c['too_old']:>8}"
        )
    lines.append("")
    lines.append(", ".join(f"{k.replace('_', ' ')} {v}" for k, v in health.items()))
    return "What the filters did", "\n".join(lines)
