"""The Pareto tab in a real browser: a front growing live, a picked design, provenance.

References: the generation messages of the job's WebSocket (each drawn as it
arrives, before the terminal message), the API's own answers (the saved design
read back through GET /api/designs/{id}), and the step comparison's table
(one row per compared controller).
"""

from __future__ import annotations

import base64
import itertools
import json
import urllib.request
from pathlib import Path
from typing import Any

import pytest

from .conftest import PageWatch

pytestmark = pytest.mark.timeout(240)

FRONT = "document.getElementById('plot-pareto')"


def _point_xy(pg: Any, k: int) -> dict[str, Any]:
    """Page coordinates of the k-th point of the front trace, and its index."""
    return dict(
        pg.evaluate(
            """(k) => {
      const el = document.getElementById('plot-pareto');
      const t = el.data.find((d) => d.name === 'front (NSGA-II)');
      const xa = el._fullLayout.xaxis, ya = el._fullLayout.yaxis;
      const r = el.getBoundingClientRect();
      return {x: r.left + xa._offset + xa.l2p(t.x[k]), y: r.top + ya._offset + ya.l2p(t.y[k]),
              index: t.customdata[k], n: t.x.length};
    }""",
            k,
        )
    )


def test_front_grows_live_a_click_joins_the_comparison_and_saving_keeps_provenance(
    page: PageWatch, live_server: str, tmp_path: Path
) -> None:
    pg = page.page
    pg.click("button[data-tab=pareto]")
    pg.wait_for_function("document.getElementById('pareto-obj-0').options.length > 0")
    # the design panel's controllers are drawn on the axes before any run
    pg.wait_for_function(f"{FRONT}.data && {FRONT}.data.some((d) => d.name === 'Passive')")
    pg.fill("#pareto-form-population", "48")
    pg.fill("#pareto-form-generations", "60")
    pg.click("#pareto-start")
    # live: a front is on the plot while the job is still running (generations that come
    # faster than the page redraws are drawn together, so the plot may trail the stream)
    pg.wait_for_function(
        "studio.state.pareto.running && "
        "(document.getElementById('plot-hv').data?.[0]?.x.length ?? 0) >= 3",
        polling=20,
    )
    mid = pg.evaluate(
        f"""() => ({{seen: studio.state.pareto.seen.length,
            front: {FRONT}.data.find((d) => d.name === 'front (NSGA-II)').x.length,
            hv: document.getElementById('plot-hv').data[0].x.length}})"""
    )
    assert mid["front"] > 0 and mid["hv"] >= 3, mid
    pg.wait_for_function("studio.state.pareto.run.status === 'done'", timeout=180_000)
    assert pg.inner_text("#pareto-status").startswith("Pareto front: run done")
    seen = pg.evaluate("studio.state.pareto.seen")
    assert seen == list(range(61))  # every generation delivered once, in order
    assert mid["seen"] < len(seen)
    hv = pg.evaluate("document.getElementById('plot-hv').data[0].y")
    assert len(hv) == 61 and all(b >= a for a, b in itertools.pairwise(hv))
    names = pg.evaluate(f"{FRONT}.data.map((d) => d.name)")
    assert {"Passive", "FSFB", "LQR"} <= set(names)

    # a click on a front point makes it a design of the comparison
    xy = _point_xy(pg, 3)
    pg.mouse.click(xy["x"], xy["y"])
    pg.wait_for_selector("#pareto-picked:not([hidden])")
    job_id = pg.evaluate("studio.state.pareto.run.id")
    point = pg.evaluate(
        f"studio.state.pareto.run.last.front.find((p) => p.index === {xy['index']})"
    )
    assert pg.evaluate("studio.state.picked.controller.K") == point["gain"]
    pg.screenshot(path=str(tmp_path / "pareto.png"), full_page=True)
    pg.click("button[data-tab=step]")
    pg.wait_for_selector("#metrics-table tr[data-kind=nsga2]")
    row = pg.locator("#metrics-table tr[data-kind=nsga2]").inner_text()
    assert f"NSGA-II #{xy['index']}" in row
    assert pg.evaluate(
        "document.getElementById('plot-step').data.some((d) => d.name.startsWith('NSGA-II'))"
    )

    # saving keeps the provenance: job, generation, index
    pg.click("button[data-tab=pareto]")
    pg.fill("#pareto-design-name", "pareto pick")
    pg.click("#pareto-save")
    pg.wait_for_function(
        "document.getElementById('design-list').textContent.includes('pareto pick')"
    )
    with urllib.request.urlopen(f"{live_server}/api/designs?limit=200", timeout=30) as r:
        items = json.loads(r.read())["items"]
    d = next(x for x in items if x["name"] == "pareto pick")
    prov = d["provenance"]
    assert (prov["source"], prov["job_id"], prov["generation"], prov["index"]) == (
        "nsga2",
        job_id,
        60,
        xy["index"],
    )
    assert prov["eval_id"] == point["eval_id"] and set(prov["objectives"]) == {"comfort", "travel"}
    assert d["controller"]["K"] == pytest.approx(point["gain"], rel=1e-12)
    # the saved design joins the references on the same axes
    pg.wait_for_function(f"{FRONT}.data.some((d) => d.name === 'saved: pareto pick')")
    assert page.console_errors == [] and page.server_errors == [], page.client_errors


def _link(state: dict[str, Any]) -> str:
    """A `#s=` link as the page writes it (base64url JSON, no padding)."""
    return base64.urlsafe_b64encode(json.dumps(state).encode()).decode().rstrip("=")


def _hash_state(pg: Any) -> dict[str, Any]:
    h = pg.evaluate("location.hash")
    assert h.startswith("#s="), h
    b64 = h[3:] + "=" * (-len(h[3:]) % 4)
    return dict(json.loads(base64.urlsafe_b64decode(b64)))


def test_the_tab_is_named_pareto_and_an_old_tradeoff_link_opens_it(
    browser: Any, live_server: str
) -> None:
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        pg = ctx.new_page()
        watch = PageWatch(pg)
        # links written before the rename kept the tab as "tradeoff": the same tab now
        pg.goto(f"{live_server}/#s={_link({'t': 'tradeoff'})}")
        pg.wait_for_selector("body[data-ready=true]", timeout=30_000)
        tab = pg.locator("button[data-tab=pareto]")
        assert tab.inner_text() == "Pareto"
        assert tab.get_attribute("aria-selected") == "true"
        assert pg.locator("#tab-pareto").is_visible()
        assert pg.locator("button[data-tab=tradeoff]").count() == 0
        assert "Pareto front" in pg.inner_text("#tab-pareto h2")
        assert _hash_state(pg)["t"] == "pareto"  # the link is rewritten with the new name
        assert pg.locator("#notice").is_hidden()  # nothing of the old link was lost
        assert watch.console_errors == [] and watch.server_errors == []
    finally:
        ctx.close()
