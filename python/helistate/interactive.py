"""Interactive time series for the replay report (Bokeh, JavaScript inline): zoom and pan
over a whole log, as PX4 Flight Review does. Every plot shares one time axis; long series
are thinned to at most :data:`MAX_POINTS` per line so an hour at 250 Hz stays light."""

from __future__ import annotations

import math

import numpy as np
from bokeh.embed import components
from bokeh.layouts import column
from bokeh.models import Range1d
from bokeh.models.annotations import Span
from bokeh.plotting import figure
from bokeh.resources import Resources

from helistate import _native, rotations
from helistate._arrays import FloatArray, every_kth
from helistate.estimate import STATUS_RESET, AidingResult
from helistate.replay import ReplayResult, aligned_reference_position, interpolate_quaternions

#: Points drawn per line at most; longer series keep every k-th sample.
MAX_POINTS = 4000
#: Probability mass inside the NIS band drawn beside each sensor's NIS.
NIS_BAND = 0.95

_TOOLS = "xpan,xwheel_zoom,box_zoom,reset,save,hover"


def _thin(n: int) -> slice:
    return every_kth(n, MAX_POINTS)


class _Plots:
    """Figures on one shared time axis, with the resets marked on each."""

    def __init__(self, t0: float, t1: float, resets: list[tuple[float, str]]) -> None:
        self.x_range = Range1d(start=t0, end=t1)
        self.resets = resets
        self.figures: list[figure] = []

    def new(self, title: str, y_label: str, height: int = 220) -> figure:
        f = figure(
            title=title,
            height=height,
            sizing_mode="stretch_width",
            x_range=self.x_range,
            tools=_TOOLS,
            active_scroll="xwheel_zoom",
            x_axis_label="time since the log's first IMU sample [s]",
            y_axis_label=y_label,
        )
        for t, _kind in self.resets:
            f.add_layout(
                Span(location=t, dimension="height", line_color="purple", line_dash="dashed")
            )
        self.figures.append(f)
        return f


def _line(
    f: figure, t: FloatArray, y: FloatArray, label: str, color: str, dash: str = "solid"
) -> None:
    s = _thin(len(t))
    f.line(t[s], y[s], legend_label=label, color=color, line_dash=dash)


def _band(f: figure, t: FloatArray, centre: FloatArray, half: FloatArray, label: str) -> None:
    s = _thin(len(t))
    f.varea(
        t[s],
        (centre - half)[s],
        (centre + half)[s],
        fill_alpha=0.2,
        color="#1f77b4",
        legend_label=label,
    )


def _aiding(
    p: _Plots, name: str, a: AidingResult, t0: float, dof: int, unit: str, scale: float
) -> None:
    if len(a.t) == 0:
        return
    t = a.t - t0
    innov = a.innovation.reshape(len(t), -1) * scale
    sigma = a.innovation_sigma.reshape(len(t), -1) * scale
    # Samples the filter did not process (before it started, or not used: a barometer near
    # the ground) have no innovation: gaps, not zeros.
    unprocessed = ~(a.accepted | a.rejected | (a.status == STATUS_RESET))
    innov[unprocessed] = np.nan
    sigma[unprocessed] = np.nan
    f = p.new(f"{name}: innovations with ±3σ (rejected ×)", f"innovation [{unit}]")
    for j in range(innov.shape[1]):
        palette = ("#1f77b4", "#ff7f0e", "#2ca02c")[j % 3]
        _line(f, t, innov[:, j], f"component {j + 1}", palette)
        _line(f, t, 3 * sigma[:, j], f"±3σ {j + 1}", palette, dash="dotted")
        _line(f, t, -3 * sigma[:, j], f"±3σ {j + 1}", palette, dash="dotted")
    rej = a.rejected
    if np.any(rej):
        f.scatter(t[rej], innov[rej, 0], marker="x", size=7, color="red", legend_label="rejected")
    g = p.new(f"{name}: NIS and its {NIS_BAND:.0%} χ² band ({dof} dof)", "NIS", height=180)
    ok = np.isfinite(a.nis)
    s = _thin(int(np.count_nonzero(ok)))
    g.scatter(t[ok][s], a.nis[ok][s], size=3, color="#1f77b4", legend_label="NIS")
    tail = (1.0 - NIS_BAND) / 2.0
    for q in (tail, 1.0 - tail):
        g.add_layout(
            Span(
                location=_native.chi2_quantile(q, dof),
                dimension="width",
                line_color="black",
                line_dash="dotted",
            )
        )
    if np.any(rej):
        g.scatter(t[rej], a.nis[rej], marker="x", size=7, color="red", legend_label="rejected")


def replay_plots(r: ReplayResult) -> tuple[str, str]:
    """``(head, body)`` HTML of the interactive replay plots: attitude with ±3σ against the
    autopilot and the truth, position and velocity with GPS, innovations and NIS of every
    aiding sensor with χ² bands, rejected samples and resets marked."""
    t0 = float(r.log.imu_t[0])
    att = r.attitude
    resets = [
        (float(t) - t0, k) for t, k in zip(r.estimate.resets.t, r.estimate.resets.kind, strict=True)
    ]
    p = _Plots(float(att.t[0]) - t0, float(att.t[-1]) - t0, resets)
    ours = np.degrees(att.euler)
    sigma = 3 * np.degrees(att.attitude_sigma)
    refs = [(n, ref) for n, ref in (("autopilot", r.log.autopilot), ("truth", r.log.truth)) if ref]
    # References resampled on our time base: one x axis, and yaw compared without 360° jumps.
    ref_euler = {}
    for n, ref in refs:
        e = np.degrees(
            rotations.to_euler(interpolate_quaternions(ref.attitude_t, ref.quaternion, att.t))
        )
        e[(att.t < ref.attitude_t[0]) | (att.t > ref.attitude_t[-1])] = np.nan  # no extrapolation
        ref_euler[n] = e
    for i, name in enumerate(("roll", "pitch", "yaw")):
        f = p.new(f"{name}: helistate ±3σ, autopilot, truth", f"{name} [deg]")
        _band(f, att.t - t0, ours[:, i], sigma[:, i], "helistate ±3σ")
        for (label, _), color in zip(refs, ("#d62728", "black"), strict=False):
            _line(f, att.t - t0, ref_euler[label][:, i], label, color)
        _line(f, att.t - t0, ours[:, i], "helistate", "#1f77b4")
    est = r.estimate
    if est.position is not None and est.velocity is not None:
        assert est.position_sigma is not None and est.velocity_sigma is not None
        aligned = {
            n: ap
            for n, ref in refs
            if (ap := aligned_reference_position(ref, est.t, est.position)) is not None
        }
        for what, x, sig, unit in (
            ("position", est.position, est.position_sigma, "m"),
            ("velocity", est.velocity, est.velocity_sigma, "m/s"),
        ):
            for i, axis in enumerate(("north", "east", "down")):
                f = p.new(
                    f"{what} {axis}: helistate ±3σ, GPS, autopilot, truth",
                    f"{what} {axis} [{unit}]",
                )
                _band(f, est.t - t0, x[:, i], 3 * sig[:, i], "helistate ±3σ")
                if what == "position":
                    s = _thin(len(r.log.gps_t))
                    f.scatter(
                        r.log.gps_t[s] - t0,
                        r.log.gps[s, i],
                        size=3,
                        color="gray",
                        legend_label="GPS",
                    )
                    for label, color in (("autopilot", "#d62728"), ("truth", "black")):
                        if label in aligned:
                            _line(f, est.t - t0, aligned[label][:, i], label, color)
                _line(f, est.t - t0, x[:, i], "helistate", "#1f77b4")
    aiding = est if est.position is not None else att
    _aiding(p, "inclinometers", aiding.inclinometer, t0, 2, "deg", math.degrees(1.0))
    _aiding(p, "compass", aiding.compass, t0, 1, "deg", math.degrees(1.0))
    _aiding(p, "GPS position", aiding.gps, t0, 3, "m", 1.0)
    _aiding(p, "GPS velocity", aiding.gps_velocity, t0, 3, "m/s", 1.0)
    _aiding(p, "barometer", aiding.baro, t0, 1, "m", 1.0)
    for f in p.figures:
        f.legend.click_policy = "hide"
    script, div = components(column(*p.figures, sizing_mode="stretch_width"))
    # Only the core library, inline: the report opens offline (1.3 MB instead of 3.9 MB).
    return Resources(mode="inline", components=["bokeh"]).render() + script, div
