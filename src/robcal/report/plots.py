"""Figures written to PNG files with matplotlib's Agg backend (no display needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from numpy.typing import NDArray

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from robcal.adequacy import Structure
from robcal.estimators import LABELS
from robcal.study import StudyRow
from robcal.units import display_factor, display_unit

FloatArray = NDArray[np.float64]

#: At most this many points in a scatter plot: a report of a million poses stays fast (a few
#: seconds) and its PNGs small. Larger sets are shown by :func:`subsample`, evenly spaced.
MAX_POINTS = 20_000


def subsample(n: int, cap: int = MAX_POINTS) -> NDArray[np.intp]:
    """Indices of at most ``cap`` of ``n`` points, evenly spaced over ``0..n-1`` (all if fewer)."""
    if n <= cap:
        return np.arange(n, dtype=np.intp)
    return np.unique(np.linspace(0, n - 1, cap).round().astype(np.intp))


def sample_note(n: int, cap: int = MAX_POINTS) -> str:
    """What a caption says when a scatter plot of ``n`` poses shows a subsample, else ``""``."""
    return "" if n <= cap else f" ({subsample(n, cap).size:,} of {n:,} poses shown, evenly spaced)"


def _save(fig: Any, path: str | Path) -> Path:
    """Lay out, write (PNG, 110 dpi) and close ``fig``; the path written."""
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def study_boxplot(
    rows: Sequence[StudyRow], path: str | Path, noise_floor: float | None = None
) -> Path:
    """Box plot of the validation RMS against true distances: one panel per noise model.

    Parameters
    ----------
    rows : sequence of StudyRow
        From :func:`robcal.study.noise_study`.
    path : path of the PNG to write.
    noise_floor : float, optional
        Drawn as a dashed line (mm).
    """
    noises = list(dict.fromkeys(r.noise for r in rows))
    methods = [m for m in LABELS if any(r.method == m for r in rows)]
    fig, axes = plt.subplots(1, len(noises), figsize=(4.2 * len(noises), 4.4), sharey=True,
                             squeeze=False)  # fmt: skip
    for ax, noise in zip(axes[0], noises, strict=True):
        data = [[r.rms_true for r in rows if r.noise == noise and r.method == m] for m in methods]
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(methods) + 1), [LABELS[m] for m in methods], rotation=45,
                      ha="right")  # fmt: skip
        ax.set_yscale("log")
        ax.set_title(noise.replace("_", " + "))
        if noise_floor is not None:
            ax.axhline(noise_floor, color="grey", ls="--", lw=0.8)
        ax.grid(True, which="both", axis="y", alpha=0.3)
    axes[0][0].set_ylabel("validation RMS vs true distances (mm)")
    n_seeds = len({r.seed for r in rows})
    fig.suptitle(f"The paper's scenario, {n_seeds} seeds per noise model")
    return _save(fig, path)


def validation_histograms(
    before: FloatArray, after: FloatArray, path: str | Path, quantity: str = "distance"
) -> Path:
    """Histograms of validation errors before and after calibration (mm).

    ``quantity`` is ``"distance"`` (signed errors) or ``"position"`` (error lengths).
    """
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, errors, title, color in (
        (axes[0], before, "before (nominal model)", "tab:red"),
        (axes[1], after, "after calibration", "tab:green"),
    ):
        ax.hist(errors, bins=min(40, max(5, errors.size // 4)), color=color, alpha=0.8)
        rms = float(np.sqrt(np.mean(errors**2))) if errors.size else float("nan")
        ax.set_title(f"{title}: RMS {rms:.4f} mm")
        ax.set_xlabel("predicted - measured distance (mm)" if quantity == "distance"
                      else "|predicted - measured position| (mm)")  # fmt: skip
        ax.set_ylabel("poses")
        ax.grid(True, alpha=0.3)
    return _save(fig, path)


def error_per_pose(
    rows: NDArray[np.intp],
    before: FloatArray,
    after: FloatArray,
    path: str | Path,
    quantity: str = "distance",
) -> Path:
    """Absolute validation error of each pose (by file row), before and after (mm, log scale);
    at most :data:`MAX_POINTS` poses, evenly spaced in the row order."""
    order = np.argsort(rows)
    order = order[subsample(order.size)]
    fig, ax = plt.subplots(figsize=(10, 3.8))
    ax.semilogy(rows[order], np.abs(before[order]), "o", ms=3, color="tab:red", label="before")
    ax.semilogy(rows[order], np.abs(after[order]), "o", ms=3, color="tab:green", label="after")
    ax.set_xlabel("row in the data file")
    ax.set_ylabel(f"|{quantity} error| (mm)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def singular_values(values: FloatArray, rank: int, rtol: float, path: str | Path) -> Path:
    """Singular values of the scaled Jacobian, relative to the largest, with the tolerance."""
    rel = values / values[0]
    fig, ax = plt.subplots(figsize=(7, 3.8))
    colors = ["tab:blue" if i < rank else "tab:grey" for i in range(rel.size)]
    ax.bar(np.arange(1, rel.size + 1), np.maximum(rel, 1e-17), color=colors)
    ax.axhline(rtol, color="tab:red", ls="--", lw=0.8, label=f"rank tolerance {rtol:g}")
    ax.set_yscale("log")
    ax.set_xlabel("index")
    ax.set_ylabel("singular value / largest")
    ax.set_title(f"identifiability: rank {rank} of {rel.size}")
    ax.legend()
    ax.grid(True, which="both", axis="y", alpha=0.3)
    return _save(fig, path)


def residual_structure(
    structures: Sequence[Structure], path: str | Path, reading_label: str = "reading"
) -> Path:
    """Residuals against each variable, with their smoothed trend: one small panel per variable.

    Parameters
    ----------
    structures : sequence of Structure
        From :func:`robcal.adequacy.residual_structure`; values are shown in display units
        (angles in deg).
    path : path of the PNG to write.
    reading_label : str
        What the residual is of, for the vertical axis (e.g. ``"distance"``).
    """
    n = max(1, len(structures))
    cols = min(3, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.0 * cols, 3.2 * rows), squeeze=False)
    for ax in axes.flat[len(structures) :]:
        ax.set_axis_off()
    if not structures:
        axes[0][0].text(0.5, 0.5, "no variables", ha="center", va="center")
    for ax, s in zip(axes.flat, structures, strict=False):
        factor = display_factor(s.unit)
        keep = subsample(s.x.size)
        ax.plot(s.x[keep] * factor, s.r[keep], "o", ms=2.5, color="tab:blue", alpha=0.3, mec="none")
        ax.plot(s.grid * factor, s.trend, "-", lw=1.6, color="tab:red", label="trend")
        unit = display_unit(s.unit)
        ax.set_xlabel(f"{s.name} ({unit})" if unit else s.name)
        ax.set_ylabel(f"{reading_label} residual (mm)")
        ax.set_title(f"{s.name}: r = {s.correlation:+.2f}, trend {s.trend_share:.0%}",
                     fontsize=10)  # fmt: skip
        ax.grid(True, alpha=0.3)
    fig.suptitle("residual structure: correlation r and the share of variance the trend explains")
    return _save(fig, path)


def predicted_error(
    inside_per_pose: FloatArray, limits_per_pose: FloatArray, path: str | Path
) -> Path:
    """Histograms of the predicted 1-sigma position error (mm) of sampled configurations inside
    the campaign's joint ranges and over the full joint limits (log-x when their ranges differ
    by more than ten times), with each RMS in the legend."""
    sets = [
        (np.asarray(inside_per_pose, dtype=np.float64), "inside the campaign's joint ranges",
         "tab:green"),
        (np.asarray(limits_per_pose, dtype=np.float64), "over the full joint limits", "tab:red"),
    ]  # fmt: skip
    finite = [v[np.isfinite(v)] for v, _, _ in sets]
    values = np.concatenate(finite)
    tops = [float(v.max()) if v.size else 0.0 for v in finite]
    log = bool(values.size and values.min() > 0 and max(tops) > 10.0 * min(tops))
    fig, ax = plt.subplots(figsize=(7, 3.8))
    if values.size:
        lo, hi = float(values.min()), float(values.max())
        if log:
            edges = np.geomspace(lo, hi, 41).tolist()
            ax.set_xscale("log")
        else:
            edges = np.linspace(lo, hi if hi > lo else lo + 1e-9, 41).tolist()
        for (v, label, color), f in zip(sets, finite, strict=True):
            rms = float(np.sqrt(np.mean(v**2))) if v.size else float("nan")
            ax.hist(f, bins=edges, color=color, alpha=0.5, label=f"{label}: RMS {rms:.3g} mm")
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no finite prediction", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("predicted 1-sigma position error of the tool point (mm)")
    ax.set_ylabel("configurations")
    ax.grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def plan_curve(
    n_poses: Sequence[int],
    planned: Sequence[float],
    random: Sequence[float],
    n_plan: int,
    sigma: float,
    path: str | Path,
) -> Path:
    """Predicted validation RMS (mm) against the number of poses, planned and random (log-log),
    with the plan's pose count marked and the sigma of one reading as a reference."""
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.loglog(n_poses, planned, "o-", color="tab:blue", label="planned poses")
    ax.loglog(n_poses, random, "s--", color="tab:gray", label="random poses (median of 5)")
    ax.axvline(n_plan, color="tab:blue", alpha=0.3, label=f"this plan: {n_plan} poses")
    ax.axhline(
        sigma, color="tab:red", alpha=0.4, ls=":", label=f"sigma of one reading {sigma:g} mm"
    )
    ax.set_xlabel("poses measured")
    ax.set_ylabel("predicted validation RMS after calibration (mm)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return _save(fig, path)


def plan_points(
    points: FloatArray,
    station: NDArray[np.intp],
    anchors: FloatArray | None,
    labels: Sequence[str],
    path: str | Path,
) -> Path:
    """The planned tool points in 3D (mm, robot base frame), coloured by station, with the
    anchors as stars and the base origin as a black cross (at most :data:`MAX_POINTS` points)."""
    keep = subsample(points.shape[0])
    points, station = points[keep], station[keep]
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k in np.unique(station):
        rows = station == k
        c = colors[int(k) % len(colors)]
        name = f"station {labels[int(k)]}" if anchors is not None else "tool points"
        ax.scatter(*points[rows].T, s=14, color=c, label=f"{name} ({int(rows.sum())} poses)")
        if anchors is not None:
            ax.scatter(*anchors[int(k)], marker="*", s=220, color=c, edgecolor="black",
                       label=f"anchor {labels[int(k)]}".rstrip())  # fmt: skip
    ax.scatter([0], [0], [0], marker="x", s=80, color="black", label="robot base origin")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, path)


def fleet_rms(
    names: Sequence[str],
    before: FloatArray,
    tool: FloatArray,
    after: FloatArray,
    path: str | Path,
) -> Path:
    """Validation RMS (mm, log scale) per campaign: the nominal robot with the instruments
    fitted, with the tool point fitted too, and the calibrated model; ``nan`` (a failed file)
    leaves a gap."""
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(max(6.0, min(16.0, 0.25 * len(names) + 3.0)), 3.8))
    ax.plot(x, before, "o", color="0.6", label="nominal, instruments fitted")
    ax.plot(x, tool, "s", color="tab:orange", label="nominal, tool point fitted too")
    ax.plot(x, after, "D", color="tab:blue", label="calibrated")
    for i in np.flatnonzero(~np.isfinite(after)):
        ax.text(float(i), 0.03, "no fit", transform=ax.get_xaxis_transform(), rotation=90,
                ha="center", va="bottom", fontsize=7, color="tab:red")  # fmt: skip
    ax.set_yscale("log")
    ax.set_ylabel("validation RMS (mm)")
    ax.set_xticks(x)
    labels = list(names) if len(names) <= 30 else [str(i + 1) for i in x]
    ax.set_xticklabels(labels, rotation=60 if len(names) > 6 else 0, ha="right", fontsize=7)
    ax.set_xlabel("campaign" if len(names) <= 30 else "campaign (row of the fleet table)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def colour_top(errors: Sequence[FloatArray]) -> float:
    """The top of the |error| colour scale (mm) of the 3D views: the 99th percentile of every
    finite value of ``errors`` (1 when there is none or it is 0), one scale for all."""
    finite = np.concatenate([np.asarray(e, dtype=np.float64).ravel() for e in errors])
    finite = finite[np.isfinite(finite)]
    top = float(np.percentile(finite, 99)) if finite.size else 1.0
    return top if top > 0 else 1.0


def tool_points_3d(
    points: FloatArray,
    before: FloatArray,
    after: FloatArray,
    instruments: FloatArray,
    instrument_label: str,
    path: str | Path,
) -> Path:
    """The tool points in 3D (mm, robot base frame), coloured by |error| before and after
    calibration on one colour scale, in two panels, with the instruments (draw-wire anchors as
    stars, a tracker as a triangle) and the base origin as a black cross.

    Parameters
    ----------
    points : array (n, 3)
        Tool points, mm: the nominal model at the measured joints.
    before, after : array (n,)
        Errors of each pose (mm; signed distances are shown by their size).
    instruments : array (k, 3)
        Anchor or tracker positions in the robot base frame (mm).
    instrument_label : str
        Legend text of the instruments, e.g. ``"anchor"`` or ``"laser tracker"``.
    path : str or Path
        The PNG to write.

    Notes
    -----
    At most :data:`MAX_POINTS` poses are drawn, evenly spaced (:func:`sample_note` says so).
    """
    keep = subsample(points.shape[0])
    p = np.asarray(points, dtype=np.float64)[keep]
    errors = [np.abs(np.asarray(before, dtype=np.float64)[keep]),
              np.abs(np.asarray(after, dtype=np.float64)[keep])]  # fmt: skip
    top = colour_top(errors)
    fig = plt.figure(figsize=(11, 5.0))
    marker = "*" if "anchor" in instrument_label else "^"
    for k, (e, title) in enumerate(zip(errors, ("before (nominal model)", "after calibration"),
                                       strict=True)):  # fmt: skip
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        art = ax.scatter(*p.T, c=e, s=6, cmap="viridis", vmin=0.0, vmax=top, depthshade=False)
        if instruments.size:
            ax.scatter(*np.asarray(instruments).reshape(-1, 3).T, marker=marker, s=200,
                       color="tab:red", edgecolor="black", label=instrument_label)  # fmt: skip
        ax.scatter([0], [0], [0], marker="x", s=60, color="black", label="robot base origin")
        rms = float(np.sqrt(np.mean(e**2))) if e.size else float("nan")
        ax.set_title(f"{title}: RMS {rms:.4f} mm", fontsize=10)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        ax.legend(loc="upper left", fontsize=7)
    fig.colorbar(art, ax=fig.axes, shrink=0.7, label="|error| (mm; colour scale capped at the "
                 "99th percentile)")  # fmt: skip
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


#: Length (mm) of a socket pose's stem in :func:`contact_figure`.
STEM_MM = 150.0


def plane_patch(planes: Any, k: int, points: FloatArray) -> FloatArray:
    """The corners (4, 3, mm) of plane ``k``'s patch in :func:`contact_figure`: the rectangle,
    on the identified surface, of the in-plane coordinates of ``points`` (its touches)."""
    from robcal.measurements.plane import tangent_pair

    n = planes.unit_normals()[k]
    u, v = tangent_pair(n)
    on = np.asarray(planes.points[k]) + np.asarray(planes.values).reshape(-1, 3)[k, 2] * n
    rel = np.asarray(points, dtype=np.float64) - on
    su, sv = rel @ u, rel @ v
    box = ((su.min(), sv.min()), (su.max(), sv.min()), (su.max(), sv.max()), (su.min(), sv.max()))
    return np.array([on + a * u + b * v for a, b in box])


def contact_figure(
    model: Any,
    points: FloatArray,
    label: NDArray[np.intp],
    what: str = "calibrated",
    axes: FloatArray | None = None,
) -> Any:
    """The 3D view of a contact part (a matplotlib figure; :func:`contact_3d` writes it): the
    calibrated tool points (mm, robot base frame) coloured by their plane or socket, each
    identified plane as a translucent patch over the extent of its touched points (the points
    projected onto it, the rectangle of their in-plane coordinates), each identified socket as
    a star with its label, and the base origin as a black cross.

    Parameters
    ----------
    model : Planes or FixedPoints
        The identified planes or sockets (:mod:`robcal.measurements`).
    points : array (n, 3)
        Tool points (mm) of the part's rows under the calibrated robot.
    label : array (n,)
        Each row's index into ``model.labels``.
    what : str
        Whose points and planes they are, for the title: ``"calibrated"`` (the points under
        the calibrated robot, the planes or sockets identified) or ``"planned"`` (the nominal
        robot's planned contacts on the stated ones).
    axes : array (n, 3), optional
        Each pose's flange z axis (unit vectors): for sockets a stem is drawn from the ball
        centre against it, so the view shows how the tool turns about each socket.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # type: ignore[import-untyped]

    from robcal.measurements.plane import Planes

    keep = subsample(points.shape[0])
    p, lab = np.asarray(points, dtype=np.float64), np.asarray(label, dtype=np.intp)
    fig = plt.figure(figsize=(7.0, 6.0))
    ax = fig.add_subplot(projection="3d")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    planes = isinstance(model, Planes)
    sockets = None if planes else model.positions()[0]
    for k, name in enumerate(model.labels):
        c = colors[k % len(colors)]
        mine = p[lab == k]
        shown = p[keep][lab[keep] == k]
        rows = "touches" if planes else "poses"
        ax.scatter(*shown.T, s=10, color=c, depthshade=False,
                   label=f"{name} ({mine.shape[0]} {rows})")  # fmt: skip
        if planes and mine.shape[0]:
            corners = plane_patch(model, k, mine)
            ax.add_collection3d(Poly3DCollection([corners], alpha=0.25, facecolor=c,
                                                 edgecolor=c))  # fmt: skip
            centre = corners.mean(axis=0)
            ax.text(*centre, f"plane {name}", fontsize=8, color="black")
        elif sockets is not None:
            if axes is not None:  # the stems: how the tool turns about the socket
                sel = keep[lab[keep] == k]
                ends = p[sel] - STEM_MM * np.asarray(axes)[sel]
                for a, b in zip(p[sel], ends, strict=True):
                    ax.plot(*np.stack([a, b]).T, color=c, alpha=0.5, linewidth=1.0)
            ax.scatter(*sockets[k], marker="*", s=240, color=c, edgecolor="black")
            ax.text(*sockets[k], f"  socket {name}", fontsize=8, color="black")
    ax.scatter([0], [0], [0], marker="x", s=60, color="black", label="robot base origin")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.legend(loc="upper left", fontsize=7)
    kind = "planes (translucent: the extent of their touches)" if planes else "sockets (stars)"
    whose = ("Calibrated tool points and the identified" if what == "calibrated" else
             "Planned tool points (nominal robot) and the stated")  # fmt: skip
    ax.set_title(f"{whose} {kind}{sample_note(p.shape[0])}", fontsize=9)
    return fig


def contact_3d(
    model: Any,
    points: FloatArray,
    label: NDArray[np.intp],
    path: str | Path,
    what: str = "calibrated",
    axes: FloatArray | None = None,
) -> Path:
    """Write :func:`contact_figure` as a PNG."""
    return _save(contact_figure(model, points, label, what, axes), path)
