"""Plotly figures built server-side (for scripted users and reports)."""

from __future__ import annotations

from typing import Any

import plotly.graph_objects as go

from core.simulation import Response

__all__ = ["response_figure"]


def response_figure(r: Response, names: list[str], *, title: str) -> dict[str, Any]:
    """A stacked time plot of ``names``, one subplot row per output, as Plotly JSON."""
    from plotly.subplots import make_subplots

    fig = make_subplots(rows=len(names), cols=1, shared_xaxes=True, vertical_spacing=0.03)
    for i, n in enumerate(names, start=1):
        fig.add_trace(go.Scattergl(x=r.t, y=r.outputs[n], name=n, mode="lines"), row=i, col=1)
        fig.update_yaxes(title_text=f"{n} [{r.units[n]}]", row=i, col=1)
    fig.update_xaxes(title_text="time [s]", row=len(names), col=1)
    fig.update_layout(title=title, height=220 * len(names), showlegend=False)
    out: dict[str, Any] = fig.to_plotly_json()
    # arrays are Plotly's typed-array form {"dtype", "bdata"} (base64), which Plotly.js reads
    return out
