"""Issue 11, findings 3 and 9: the phone layout, and exports that carry their units and reproduce.

Each test drives the real page as a user would and asserts on what the user sees
(element geometry, Plotly's layout) or downloads.
"""

from __future__ import annotations

import csv
import io
import json
import math
from typing import Any

import pytest

PHONE = {"width": 390, "height": 844}

#: Elements reaching past the right edge of the screen that are not inside a
#: container scrolling sideways (overflow-x auto or scroll): what a user cannot reach.
_OVERFLOW = """(width) => {
  const inScroller = (el) => {
    for (let p = el.parentElement; p && p !== document.body; p = p.parentElement) {
      const o = getComputedStyle(p).overflowX;
      if (o === 'auto' || o === 'scroll') return true;
    }
    return false;
  };
  const out = [];
  for (const el of document.querySelectorAll('body *')) {
    // inside a plot's SVG a group's box is the union of its children's unclipped
    // geometry (the spec region's shapes reach far past the axes): judge drawn
    // leaves only, and not those under a clip path
    if (el.closest('svg') && (el.tagName === 'g' || el.closest('[clip-path]'))) continue;
    const r = el.getBoundingClientRect();
    if (r.width === 0 || r.height === 0) continue;
    if (r.right > width + 0.5 && !inScroller(el))
      out.push(`${el.tagName.toLowerCase()}#${el.id} right=${Math.round(r.right)}`);
  }
  return {scrollWidth: document.documentElement.scrollWidth, out};
}"""

_TABS = ["step", "poles", "ga", "road", "analysis", "pareto"]


def _phone(browser: Any, live_server: str) -> Any:
    ctx = browser.new_context(viewport=PHONE, is_mobile=True, has_touch=True)
    pg = ctx.new_page()
    pg.goto(live_server + "/")
    pg.wait_for_selector("body[data-ready=true]", timeout=30_000)
    pg.wait_for_function("document.getElementById('plot-step').data?.length > 0", timeout=30_000)
    return pg


def test_phone_has_no_horizontal_scroll_on_any_tab(browser: Any, live_server: str) -> None:
    pg = _phone(browser, live_server)
    try:
        # the panels too: open every one of them
        pg.evaluate("document.querySelectorAll('.sidebar details').forEach(d => d.open = true)")
        for tab in _TABS:
            pg.click(f"button[data-tab={tab}]")
            pg.wait_for_timeout(300)
            seen = pg.evaluate(_OVERFLOW, PHONE["width"])
            assert seen["out"] == [], f"tab {tab}: {seen['out'][:5]}"
            assert seen["scrollWidth"] <= PHONE["width"], tab
    finally:
        pg.context.close()


def test_phone_shows_a_plot_first_and_panels_collapsed_below(
    browser: Any, live_server: str
) -> None:
    pg = _phone(browser, live_server)
    try:
        plot = pg.locator("#plot-step").bounding_box()
        assert plot is not None
        assert plot["y"] < PHONE["height"]  # the plot starts on the first screen
        assert plot["y"] + 200 < PHONE["height"]  # and a good part of it is visible
        assert plot["width"] <= PHONE["width"]
        panels = pg.locator("#panels").bounding_box()
        assert panels is not None and panels["y"] > plot["y"]  # the panels below the plots
        opened = pg.evaluate(
            "[...document.querySelectorAll('.sidebar > details')].map(d => d.open)"
        )
        assert opened and not any(opened)  # collapsed: one tap opens a panel
        pg.click("#panels summary >> nth=0")
        assert pg.evaluate("document.querySelector('.sidebar > details').open")
        # the top bar's link takes the user to the panels
        assert pg.locator("#to-panels").is_visible()
    finally:
        pg.context.close()


def test_desktop_keeps_the_sidebar_beside_the_plots(page: Any) -> None:
    pg = page.page
    side = pg.locator("#panels").bounding_box()
    plot = pg.locator("#plot-step").bounding_box()
    assert side is not None and plot is not None
    assert side["x"] + side["width"] <= plot["x"]  # side by side, panels on the left
    assert not pg.locator("#to-panels").is_visible()
    assert all(pg.evaluate("[...document.querySelectorAll('.sidebar > details')].map(d => d.open)"))


def _intersects(a: dict[str, float], b: dict[str, float]) -> bool:
    return not (
        a["x"] + a["width"] <= b["x"]
        or b["x"] + b["width"] <= a["x"]
        or a["y"] + a["height"] <= b["y"]
        or b["y"] + b["height"] <= a["y"]
    )


@pytest.mark.parametrize("viewport", [PHONE, {"width": 1440, "height": 900}])
def test_plotly_toolbar_is_clear_of_the_legend(
    browser: Any, live_server: str, viewport: dict[str, int]
) -> None:
    ctx = browser.new_context(viewport=viewport)
    pg = ctx.new_page()
    try:
        pg.goto(live_server + "/")
        pg.wait_for_selector("body[data-ready=true]", timeout=30_000)
        pg.wait_for_function(
            "document.getElementById('plot-step').data?.length > 1", timeout=30_000
        )
        pg.locator("#plot-step").scroll_into_view_if_needed()
        pg.hover("#plot-step")  # the toolbar shows on hover
        bar = pg.locator("#plot-step .modebar").bounding_box()
        legend = pg.locator("#plot-step .legend").bounding_box()
        plot_area = pg.locator("#plot-step .nsewdrag >> nth=0").bounding_box()
        assert bar is not None and legend is not None and plot_area is not None
        assert (
            pg.evaluate("getComputedStyle(document.querySelector('#plot-step .modebar')).opacity")
            != "0"
        )
        assert not _intersects(bar, legend), (bar, legend)
        assert not _intersects(bar, plot_area), (bar, plot_area)
        assert bar["x"] + bar["width"] <= viewport["width"]
    finally:
        ctx.close()


def _download(pg: Any, button: str) -> str:
    with pg.expect_download(timeout=60_000) as d:
        pg.click(button)
    path = d.value.path()
    with open(path, encoding="utf-8") as f:
        return f.read()


def _close(a: float | None, b: float | None) -> bool:
    if a is None or b is None:
        return a is b
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


def test_csv_export_has_time_s_units_and_metrics(page: Any) -> None:
    pg = page.page
    text = _download(pg, "#export-csv")
    head = [ln for ln in text.splitlines() if ln.startswith("#")]
    body = [ln for ln in text.splitlines() if not ln.startswith("#")]
    rows = list(csv.reader(io.StringIO("\n".join(body))))
    cols = rows[0]
    assert cols[0] == "time_s"
    assert all(c.endswith("]") and " [" in c for c in cols[1:])  # every column has its unit
    assert "Passive: body_position [m]" in cols
    # every sample of the grid, not the plot's decimated series: the quarter-car step is
    # 5 s at 1 ms (core/models/vehicles.py step_grid), so 5001 rows
    t = [float(r[0]) for r in rows[1:]]
    assert len(t) == 5001
    assert t[0] == 0.0 and math.isclose(t[-1], 5.0, rel_tol=1e-12)
    # the metrics block: one row per metric, one column per controller, the unit in the label
    metric_rows = list(csv.reader(io.StringIO("\n".join(ln[2:] for ln in head[2:]))))
    header = metric_rows[0]
    assert header[:2] == ["metric", "key"] and "Passive" in header
    keys = {r[1]: r for r in metric_rows[1:]}
    mp = keys["body_position_overshoot_pct"]
    assert "[%]" in mp[0]
    shown = pg.evaluate(
        "window.studio.state.lastStep"
        ".map(r => [r.label, r.sim.metrics.body_position_overshoot_pct])"
    )
    for label, value in shown:
        assert _close(float(mp[header.index(label)]), value)


def test_json_export_reproduces_every_number_through_the_api(page: Any, live_server: str) -> None:
    import urllib.request

    pg = page.page
    data = json.loads(_download(pg, "#export-json"))
    assert data["vehicle"] == "quarter-car"
    # the full resolved parameters, not the overrides: every preset field
    assert {"sprung_mass", "unsprung_mass", "tyre_stiffness"} <= set(data["params"])
    assert data["specs"]["overshoot_pct"] == 25
    assert data["scenario"]["road"]["kind"] == "step"
    labels = [r["label"] for r in data["results"]]
    assert "Passive" in labels and "LQR" in labels
    for r in data["results"]:
        assert len(r["controller"]["K"]) == 4  # the gain of the quarter-car's 4 states
        req = urllib.request.Request(
            live_server + "/api/simulate",
            data=json.dumps(r["request"]).encode(),
            headers={"content-type": "application/json"},
        )
        with urllib.request.urlopen(req, timeout=60) as res:
            again = json.loads(res.read())
        assert set(again["metrics"]) == set(r["metrics"])
        for k, v in r["metrics"].items():
            assert _close(again["metrics"][k], v), (r["label"], k, again["metrics"][k], v)
        assert again["controller"]["K"] == r["controller"]["K"]
        assert len(again["t"]) == len(r["t"]) == 5001
