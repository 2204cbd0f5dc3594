"""A campaign's report: per swept field, the RMS errors and ANEES against the swept value
with 95 % intervals over the seeds; per sweep point, the seed-averaged NEES against its χ²
band; divergence counts; all in one self-contained ``report.html``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from helistate import _native
from helistate._io import atomic_binary
from helistate.campaign import BAND_PROBABILITY, NEES_DOF, SETTLE_S
from helistate.campaign_store import ResultStore
from helistate.report import embedded_figure, section, table, write_report

#: Sweep points drawn in the NEES-against-time figure at most.
MAX_NEES_PANELS = 12
_Z95 = 1.959963984540054  # two-sided 95 % normal quantile


def _mean_ci(x: pd.Series) -> tuple[float, float, int]:
    """Mean, half-width of its 95 % interval (normal, seed-to-seed spread) and count."""
    v = x.to_numpy(dtype=float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return math.nan, math.nan, 0
    half = _Z95 * float(np.std(v, ddof=1)) / math.sqrt(len(v)) if len(v) > 1 else math.nan
    return float(np.mean(v)), half, len(v)


def _save(fig: Any, path: Path) -> None:
    with atomic_binary(path) as f:
        fig.savefig(f, format="png", dpi=110)
    plt.close(fig)


def _groups(df: pd.DataFrame, field: str, fields: list[str]) -> list[tuple[str, pd.DataFrame]]:
    """The runs split by feedback and the other swept fields: one line per group."""
    others = ["feedback", *(f"value.{f}" for f in fields if f != field)]
    out = []
    for key, g in df.groupby(others, sort=True):
        keys = key if isinstance(key, tuple) else (key,)
        label = ", ".join(
            f"{k} feedback" if col == "feedback" else f"{col.removeprefix('value.')} = {k}"
            for col, k in zip(others, keys, strict=True)
        )
        out.append((label, g))
    return out


def sweep_figure(df: pd.DataFrame, field: str, fields: list[str], path: Path) -> None:
    """Filter RMS (attitude, position) and ANEES (both filters) against one swept field,
    mean and 95 % interval over the seeds of each point, a line per group of the rest."""
    ok = df[~df["diverged"]]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    panels = [
        ("filter.attitude_rms_deg", "filter attitude RMS [deg]", None),
        ("filter.position_rms_m", "filter position RMS [m]", None),
        ("attitude.anees", "attitude ANEES", NEES_DOF[0]),
        ("position.anees", "position ANEES", NEES_DOF[1]),
    ]
    numeric = pd.api.types.is_numeric_dtype(ok[f"value.{field}"])
    for ax, (col, name, dof) in zip(axes.flat, panels, strict=True):
        for i, (label, g) in enumerate(_groups(ok, field, fields)):
            stats = [(v, *_mean_ci(h[col])) for v, h in g.groupby(f"value.{field}", sort=True)]
            xs = [s[0] for s in stats] if numeric else list(range(len(stats)))
            ax.errorbar(
                xs,
                [s[1] for s in stats],
                yerr=[0.0 if math.isnan(s[2]) else s[2] for s in stats],
                fmt="o-",
                color=f"C{i}",
                capsize=3,
                label=label or "all runs",
            )
            if not numeric:
                ax.set_xticks(xs, [str(s[0]) for s in stats])
        if dof is not None:
            ax.axhline(dof, color="k", ls=":", lw=1.0, label=f"{dof} (consistent)")
        ax.set_xlabel(field)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Against {field}: mean and 95 % interval over the seeds of each point")
    fig.tight_layout()
    _save(fig, path)


def nees_figure(df: pd.DataFrame, nees: pd.DataFrame, path: Path) -> int:
    """Seed-averaged NEES against time per sweep point and feedback, with the χ² band of
    that average; returns the number of panels drawn."""
    ok = df[~df["diverged"]]
    keys = list(ok.groupby(["point", "feedback"], sort=True).groups)[:MAX_NEES_PANELS]
    if not keys:
        return 0
    cols = min(3, len(keys))
    rows = math.ceil(len(keys) / cols)
    width = max(4.2 * cols, 8.0)  # room for the title over a single panel
    fig, axes = plt.subplots(rows, cols, figsize=(width, 3.0 * rows + 0.4), squeeze=False)
    tail = (1.0 - BAND_PROBABILITY) / 2.0
    for ax, (point, fb) in zip(axes.flat, keys, strict=False):
        runs = ok[(ok["point"] == point) & (ok["feedback"] == fb)]
        series = nees[nees["run"].isin(runs["run"])]
        n = runs["run"].nunique()
        mean = series.groupby("t", sort=True)[["attitude", "position"]].mean()
        for j, name in enumerate(("attitude", "position")):
            ax.plot(mean.index, mean[name], f"C{j}", lw=1.0, label=name)
        dof = NEES_DOF[0]
        lo, hi = (_native.chi2_quantile(q, dof * n) / n for q in (tail, 1.0 - tail))
        ax.axhspan(
            lo, hi, color="0.85", alpha=0.6, label=f"{BAND_PROBABILITY:.0%} χ² band, {n} runs"
        )
        ax.axvspan(0.0, SETTLE_S, color="0.6", alpha=0.15)
        values = runs.filter(like="value.").iloc[0].to_dict() if len(runs) else {}
        title = ", ".join(f"{k.removeprefix('value.')}={v}" for k, v in values.items()) or "all"
        ax.set_title(f"{title} ({fb})", fontsize=8)
        ax.set_xlabel("time [s]", fontsize=8)
        ax.set_ylabel("NEES (6 dof)", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    for ax in list(axes.flat)[len(keys) :]:
        ax.set_visible(False)
    fig.suptitle("Seed-averaged NEES per sweep point (start-up shaded: left out of ANEES)")
    fig.tight_layout()
    _save(fig, path)
    return len(keys)


def point_table(df: pd.DataFrame, fields: list[str]) -> str:
    """Per point and feedback: runs, divergences (and the earliest time), mean RMS, ANEES."""
    headers = [*fields, "feedback", "runs", "diverged", "first divergence [s]"]
    metrics = [
        ("filter.attitude_rms_deg", "attitude RMS [deg]"),
        ("filter.position_rms_m", "position RMS [m]"),
        ("attitude.anees", "attitude ANEES"),
        ("position.anees", "position ANEES"),
    ]
    headers += [m for _, m in metrics]
    rows = []
    for (_, fb), g in df.groupby(["point", "feedback"], sort=True):
        first = g.iloc[0]
        div = g[g["diverged"]]
        row: list[Any] = [*(first[f"value.{f}"] for f in fields), fb, len(g), len(div)]
        row.append(float(div["diverged_at_s"].min()) if len(div) else None)
        for col, _ in metrics:
            mean, half, _n = _mean_ci(g.loc[~g["diverged"], col])
            row.append(f"{mean:.4g} ± {half:.2g}" if np.isfinite(half) else mean)
        rows.append(row)
    if not fields:
        headers = headers[0:]
    body = table(headers, rows, "Per sweep point: mean ± 95 % interval over its seeds")
    return body


def write_campaign_report(out: str | Path, command: str) -> list[Path]:
    """Figures and ``report.html`` of the campaign stored at ``out``; returns their paths."""
    root = Path(out)
    store = ResultStore(root)
    manifest = store.manifest()
    df = store.runs()
    nees = store.nees()
    fields = list(manifest["sweeps"])
    written: list[Path] = []
    blocks = []
    for field in fields:
        path = root / f"sweep_{field.replace('.', '_')}.png"
        sweep_figure(df, field, fields, path)
        written.append(path)
        blocks.append(embedded_figure(path, f"filter RMS and ANEES against {field}"))
    nees_path = root / "nees_per_point.png"
    panels = nees_figure(df, nees, nees_path)
    if panels:
        written.append(nees_path)
        shown = f" (the first {panels})" if panels < df["point"].nunique() else ""
        blocks.append(embedded_figure(nees_path, f"NEES against time per sweep point{shown}"))
    diverged = int(df["diverged"].sum())
    summary = table(
        ["quantity", "value"],
        [
            ["runs stored", len(df)],
            ["runs in the campaign", manifest["runs"]],
            ["sweep points", manifest["points"]],
            ["seeds per point", manifest["seeds"]],
            ["diverged", diverged],
            ["wall time of the runs [s]", float(df["wall_time_s"].sum())],
        ],
        "Campaign",
    )
    blocks.insert(0, section("Summary", summary + point_table(df, fields)))
    report = root / "report.html"
    config = [
        ("Base scenario (scenario.toml)", (root / "scenario.toml").read_text(encoding="utf-8"))
    ]
    config.append(
        ("Campaign (campaign.json)", (root / "campaign.json").read_text(encoding="utf-8"))
    )
    warnings = (
        [f"{diverged} of {len(df)} runs diverged (see the per-point table)"] if diverged else []
    )
    fallbacks = int(df["riccati_fallbacks"].sum())
    if fallbacks:
        warnings.append(
            f"{fallbacks} controller frames over {int((df['riccati_fallbacks'] > 0).sum())} runs "
            "kept the last good gain because their Riccati solve failed"
        )
    write_report(
        report,
        f"Campaign: {len(df)} runs over {manifest['points']} points",
        blocks,
        command,
        configuration=config,
        warnings=warnings,
    )
    return [*written, report]
