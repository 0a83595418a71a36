"""Interactive figures of the HTML reports (plotly): the 3D view of the tool points, the
residual structure and a contact part's planes or sockets, each a ``<div>`` that
:func:`plotly_script` (plotly.js, inline, once per report) draws offline.

The static PNGs of :mod:`robcal.report.plots` stay the figures for papers; these show the same
content, turnable and with hover text. Scatter plots are capped as the PNGs are
(:func:`robcal.report.plots.subsample`).
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio
import plotly.offline
from numpy.typing import NDArray
from plotly.subplots import make_subplots

from robcal.adequacy import Structure
from robcal.report import plots
from robcal.units import display_factor, display_unit

FloatArray = NDArray[np.float64]

#: The plotly options every report figure is drawn with: no plotly logo, nothing fetched
#: (``plotlyServerURL`` empty: the modebar offers no "edit in the cloud").
CONFIG: dict[str, Any] = {"displaylogo": False, "responsive": True, "plotlyServerURL": ""}
#: Colours of a contact part's planes or sockets (plotly's default cycle).
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22", "#17becf")  # fmt: skip
_SCENE = {"xaxis_title": "x (mm)", "yaxis_title": "y (mm)", "zaxis_title": "z (mm)",
          "aspectmode": "data"}  # fmt: skip

#: The 3D view's colour bar: |error| on the scale :func:`robcal.report.plots.colour_top` caps.
COLOUR_TITLE = "|error| (mm),<br>capped at the<br>99th percentile"


#: plotly.js beside a fleet's campaign folders (``robcal batch``): each campaign's report.html
#: loads ``../plotly.min.js`` rather than holding its own 4.8 MB copy.
SHARED_JS = "plotly.min.js"
#: With plotly.js from a file that is missing (a campaign's folder copied without its fleet),
#: the figures' PNGs are shown open instead of empty interactive boxes.
_FALLBACK = """<script>if (typeof Plotly === "undefined") addEventListener("DOMContentLoaded",
() => { for (const d of document.querySelectorAll("figure details")) d.open = true;
for (const v of document.querySelectorAll("figure .interactive")) v.hidden = true; });</script>"""


def plotly_script(src: str | None = None) -> str:
    """plotly.js for a report with interactive figures: inline, one ``<script>`` (about
    4.8 MB), so that the report works offline and fetches nothing; or, with ``src`` (a
    relative path such as ``../plotly.min.js``, see :func:`write_plotly_js`), loaded from that
    local file, the PNGs shown instead when it is not there."""
    if src is not None:
        return f'<script src="{html.escape(src)}"></script>{_FALLBACK}'
    js = plotly.offline.get_plotlyjs().replace("</script", "<\\/script")
    return f'<script type="text/javascript">{js}</script>'


def write_plotly_js(folder: Path) -> Path:
    """Write plotly.js as :data:`SHARED_JS` into ``folder`` (the fleet's); the path."""
    path = Path(folder) / SHARED_JS
    path.write_text(plotly.offline.get_plotlyjs(), encoding="utf-8")
    return path


def figure_div(fig: go.Figure, div_id: str, height: str = "620px") -> str:
    """``fig`` as a ``<div id=div_id>`` with the script that draws it (plotly.js not included:
    :func:`plotly_script` must come before it in the page)."""
    out: str = pio.to_html(fig, full_html=False, include_plotlyjs=False, div_id=div_id,
                           config=CONFIG, default_height=height, default_width="100%")  # fmt: skip
    return out


def figure_block(stem: str, caption: str, image: str, div: str | None) -> str:
    """A report's ``<figure id=stem>``: the interactive ``div`` when there is one, with the
    static PNG (``image``, an ``<img>`` tag; the file ``stem.png`` of the output folder) in a
    closed ``<details>`` below it, else the PNG itself."""
    e = html.escape
    if div is None:
        return f'<figure id="{e(stem)}">{image}<figcaption>{e(caption)}</figcaption></figure>'
    return (f'<figure id="{e(stem)}"><div class="interactive">{div}</div>'
            f"<figcaption>{e(caption)}</figcaption><details><summary>Static image "
            f"({e(stem)}.png in the output folder, for papers)</summary>{image}</details>"
            "</figure>")  # fmt: skip


def _base_origin() -> go.Scatter3d:
    return go.Scatter3d(x=[0.0], y=[0.0], z=[0.0], mode="markers", name="robot base origin",
                        marker={"symbol": "square", "size": 4, "color": "black"},
                        hovertemplate="robot base origin<extra></extra>")  # fmt: skip


def _hover(kind: str, n_joints: int) -> str:
    """The hover text of a tool point: its file row, joints (deg), errors before and after."""
    joints = ", ".join(f"%{{customdata[{j + 1}]:.2f}}" for j in range(n_joints))
    b, a = n_joints + 1, n_joints + 2
    sign = "+" if kind == "distance" else ""  # a signed distance; a position's error length
    return (f"pose: row %{{customdata[0]:.0f}} of the data file<br>joints (deg): {joints}<br>"
            f"{kind} error before: %{{customdata[{b}]:{sign}.4f}} mm<br>"
            f"{kind} error after: %{{customdata[{a}]:{sign}.4f}} mm"
            "<extra>%{fullData.name}</extra>")  # fmt: skip


def tool_points_figure(
    points: FloatArray,
    rows: NDArray[np.intp],
    q_deg: FloatArray,
    before: FloatArray,
    after: FloatArray,
    instruments: FloatArray,
    instrument_label: str,
    kind: str = "distance",
    instrument_names: Sequence[str] = (),
) -> go.Figure:
    """The tool points in 3D (mm, robot base frame), coloured by |error| on one colour scale
    (its bar in mm), before or after calibration (two traces, buttons to switch), with the
    instruments (draw-wire anchors or the tracker) and the base origin; what
    :func:`robcal.report.plots.tool_points_3d` draws, turnable.

    Parameters
    ----------
    points : array (n, 3)
        Tool points, mm.
    rows : array (n,)
        Each pose's row in the data file (the hover text names it).
    q_deg : array (n, n_joints)
        Each pose's joints, deg.
    before, after : array (n,)
        Errors of each pose (mm), shown by their size; the hover text gives them signed.
    instruments : array (k, 3)
        Anchor or tracker positions (mm).
    instrument_label : str
        Their legend name, e.g. ``"draw-wire anchors"``.
    kind : str
        What the error is of (``"distance"``, ``"position"``).
    instrument_names : sequence of str
        Each instrument's label (a station's), for its hover text.

    At most :data:`robcal.report.plots.MAX_POINTS` poses, evenly spaced.
    """
    keep = plots.subsample(np.asarray(points).shape[0])
    p = np.asarray(points, dtype=np.float64)[keep]
    signed = [np.asarray(before, dtype=np.float64)[keep], np.asarray(after, dtype=np.float64)[keep]]
    q = np.asarray(q_deg, dtype=np.float64)[keep]
    custom = np.column_stack([np.asarray(rows, dtype=np.float64)[keep], q, *signed])
    top = plots.colour_top([np.abs(s) for s in signed])
    fig = go.Figure()
    titles = []
    for k, (s, name) in enumerate(zip(signed, ("before calibration (nominal model)",
                                               "after calibration"), strict=True)):  # fmt: skip
        fig.add_trace(go.Scatter3d(
            x=p[:, 0].astype(np.float32), y=p[:, 1].astype(np.float32),
            z=p[:, 2].astype(np.float32), mode="markers", name=name, visible=k == 0,
            marker={"size": 3, "color": np.abs(s), "coloraxis": "coloraxis"},
            customdata=custom.astype(np.float32), hovertemplate=_hover(kind, q.shape[1]),
        ))  # fmt: skip
        rms = float(np.sqrt(np.mean(s**2))) if s.size else float("nan")
        titles.append(f"|{kind} error| {name}: RMS {rms:.4f} mm{plots.sample_note(len(rows))}")
    inst = np.asarray(instruments, dtype=np.float64).reshape(-1, 3)
    names = list(instrument_names) or [""] * inst.shape[0]
    fig.add_trace(go.Scatter3d(
        x=inst[:, 0], y=inst[:, 1], z=inst[:, 2], mode="markers", name=instrument_label,
        marker={"symbol": "diamond", "size": 8, "color": "#d62728",
                "line": {"color": "black", "width": 1}},
        text=[f"{instrument_label}: {n}" if n else instrument_label for n in names],
        hovertemplate="%{text}<br>(%{x:.1f}, %{y:.1f}, %{z:.1f}) mm<extra></extra>",
    ))  # fmt: skip
    fig.add_trace(_base_origin())
    buttons = [{"label": label, "method": "update",
                "args": [{"visible": [k == 0, k == 1, True, True]}, {"title.text": titles[k]}]}
               for k, label in enumerate(("before", "after"))]  # fmt: skip
    fig.update_layout(
        title={"text": titles[0], "font": {"size": 13}}, scene=_SCENE,
        coloraxis={"cmin": 0.0, "cmax": top, "colorscale": "Viridis",
                   "colorbar": {"title": {"text": COLOUR_TITLE}}},
        updatemenus=[{"type": "buttons", "direction": "right", "buttons": buttons,
                      "x": 0.0, "y": 1.0, "xanchor": "left", "yanchor": "bottom"}],
        legend={"x": 0.0, "y": 0.9}, margin={"l": 0, "r": 0, "t": 70, "b": 0},
    )  # fmt: skip
    return fig


def structure_figure(structures: Sequence[Structure], reading_label: str = "reading") -> go.Figure:
    """The residual against each variable with its smoothed trend, one panel per variable
    (what :func:`robcal.report.plots.residual_structure` draws); values in display units, the
    residuals' points in single precision (half the size; far finer than a screen shows)."""
    n = max(1, len(structures))
    cols = min(3, n)
    nrows = -(-n // cols)
    titles = [f"{s.name}: r = {s.correlation:+.2f}, trend {s.trend_share:.0%}" for s in structures]
    fig = make_subplots(rows=nrows, cols=cols, subplot_titles=titles or ["no variables"])
    for i, s in enumerate(structures):
        row, col = i // cols + 1, i % cols + 1
        factor = display_factor(s.unit)
        keep = plots.subsample(s.x.size)
        unit = display_unit(s.unit)
        scatter = go.Scattergl if keep.size > 5_000 else go.Scatter
        fig.add_trace(scatter(
            x=(s.x[keep] * factor).astype(np.float32), y=s.r[keep].astype(np.float32),
            mode="markers", name="residual",
            marker={"size": 4, "color": "#1f77b4", "opacity": 0.35}, showlegend=i == 0,
            hovertemplate=f"{html.escape(s.name)} %{{x:.4g}} {unit}<br>residual %{{y:+.4f}} mm"
                          "<extra></extra>",
        ), row=row, col=col)  # fmt: skip
        fig.add_trace(go.Scatter(x=s.grid * factor, y=s.trend, mode="lines", name="trend",
                                 line={"color": "#d62728", "width": 2}, showlegend=i == 0),
                      row=row, col=col)  # fmt: skip
        fig.update_xaxes(title_text=f"{s.name} ({unit})" if unit else s.name, row=row, col=col)
        fig.update_yaxes(title_text=f"{reading_label} residual (mm)", row=row, col=col)
    fig.update_layout(
        title={"text": "residual structure: correlation r and the share of variance the trend "
               "explains", "font": {"size": 13}},
        height=max(360, 300 * nrows), margin={"t": 80},
    )  # fmt: skip
    fig.update_annotations(font_size=11)
    return fig


def _plane_mesh(model: Any, k: int, mine: FloatArray, name: str, colour: str) -> go.Mesh3d:
    """Plane ``k``'s patch over its touches (:func:`robcal.report.plots.plane_patch`) as two
    triangles."""
    c = plots.plane_patch(model, k, mine)
    return go.Mesh3d(x=c[:, 0], y=c[:, 1], z=c[:, 2], i=[0, 0], j=[1, 2], k=[2, 3],
                     color=colour, opacity=0.3, name=f"plane {name}", showlegend=True,
                     hovertemplate=f"plane {html.escape(name)}<extra></extra>")  # fmt: skip


def contact_figure(
    model: Any,
    points: FloatArray,
    label: NDArray[np.intp],
    what: str = "calibrated",
    axes: FloatArray | None = None,
    rows: FloatArray | None = None,
) -> go.Figure:
    """A contact part in 3D (mm, robot base frame), as
    :func:`robcal.report.plots.contact_figure` draws it: the tool points coloured by their
    plane or socket, each plane a translucent surface over its touches, each socket a marked
    point with its label, the stems of socket poses when ``axes`` (flange z axes) are given,
    and the base origin. ``rows``: each point's file row, for the hover text."""
    from robcal.measurements.plane import Planes

    keep = plots.subsample(np.asarray(points).shape[0])
    p, lab = np.asarray(points, dtype=np.float64), np.asarray(label, dtype=np.intp)
    row = np.arange(p.shape[0], dtype=np.float64) + 1 if rows is None else np.asarray(rows)
    planes = isinstance(model, Planes)
    sockets = None if planes else np.asarray(model.positions()[0])
    fig = go.Figure()
    for k, name in enumerate(model.labels):
        colour = COLOURS[k % len(COLOURS)]
        sel = keep[lab[keep] == k]
        fig.add_trace(go.Scatter3d(
            x=p[sel, 0], y=p[sel, 1], z=p[sel, 2], mode="markers", customdata=row[sel],
            name=f"{name} ({int(np.sum(lab == k))} {'touches' if planes else 'poses'})",
            marker={"size": 3, "color": colour},
            hovertemplate=f"{'plane' if planes else 'socket'} {html.escape(name)}: row "
                          "%{customdata:.0f}<br>(%{x:.2f}, %{y:.2f}, %{z:.2f}) mm<extra></extra>",
        ))  # fmt: skip
        if planes and np.any(lab == k):
            fig.add_trace(_plane_mesh(model, k, p[lab == k], name, colour))
        elif sockets is not None:
            if axes is not None and sel.size:
                fig.add_trace(_stems(p[sel], np.asarray(axes)[sel], colour, name))
            fig.add_trace(go.Scatter3d(
                x=[sockets[k, 0]], y=[sockets[k, 1]], z=[sockets[k, 2]], mode="markers+text",
                text=[f"socket {name}"], name=f"socket {name}", textposition="top center",
                marker={"symbol": "diamond", "size": 8, "color": colour,
                        "line": {"color": "black", "width": 1}},
                hovertemplate="%{text}<br>(%{x:.2f}, %{y:.2f}, %{z:.2f}) mm<extra></extra>",
            ))  # fmt: skip
    fig.add_trace(_base_origin())
    kind = "planes (translucent: the extent of their touches)" if planes else "sockets"
    whose = ("Calibrated tool points and the identified" if what == "calibrated" else
             "Planned tool points (nominal robot) and the stated")  # fmt: skip
    fig.update_layout(title={"text": f"{whose} {kind}{plots.sample_note(p.shape[0])}",
                             "font": {"size": 13}}, scene=_SCENE,
                      margin={"l": 0, "r": 0, "t": 50, "b": 0})  # fmt: skip
    return fig


def _stems(points: FloatArray, axes: FloatArray, colour: str, name: str) -> go.Scatter3d:
    """Each socket pose's stem (:data:`robcal.report.plots.STEM_MM` against its flange z axis)
    as one line trace, the stems separated by gaps."""
    ends = points - plots.STEM_MM * axes
    seg = np.full((points.shape[0] * 3, 3), np.nan)
    seg[0::3], seg[1::3] = points, ends
    return go.Scatter3d(x=seg[:, 0], y=seg[:, 1], z=seg[:, 2], mode="lines", opacity=0.5,
                        line={"color": colour, "width": 2}, name=f"stems at {name}",
                        hoverinfo="skip")  # fmt: skip
