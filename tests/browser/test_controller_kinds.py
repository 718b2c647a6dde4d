"""The controller kinds on the page come from the API, and only from it.

References: the answer of ``GET /api/controller-kinds`` fetched by the test
(its keys, labels, colours, families and descriptions, in page order), and a
changed copy of it served to the page instead: what the page shows follows
the copy, so no list of its own is left. An API that cannot be reached at
start is said on the page.
"""

from __future__ import annotations

import copy
import json
import urllib.request
from typing import Any

import pytest

from .conftest import PageWatch

pytestmark = pytest.mark.timeout(120)

#: The design panel's kinds that can be saved (the passive truck has no controller).
SAVED = {"fsfb", "lqr", "ga_lqr", "lqg"}

_OPTIONS = (
    "(id) => [...document.getElementById(id).options].map((o) => [o.value, o.textContent, o.title])"
)

_STEP_TRACES = """(label) => document.getElementById('plot-step').data
  .filter((d) => d.legendgroup === label).map((d) => d.line.color)"""


def _kinds(live_server: str) -> list[dict[str, Any]]:
    with urllib.request.urlopen(f"{live_server}/api/controller-kinds", timeout=30) as r:
        return list(json.loads(r.read())["kinds"])


def _step_drawn(pg: Any) -> None:
    pg.wait_for_function(
        "document.getElementById('plot-step').data?.length > 0 && "
        "document.querySelectorAll('#metrics-table tr[data-kind]').length >= 3",
        timeout=30_000,
    )


def _check_page_follows(pg: Any, kinds: list[dict[str, Any]]) -> None:
    """The selects, the step plot's traces and the table's rows say what `kinds` says."""
    by_key = {k["key"]: k for k in kinds}
    order = [k["key"] for k in kinds]
    # the save menu: the design panel's kinds, in the API's order, labelled and described by it
    src = pg.evaluate(_OPTIONS, "design-source")
    assert [o[0] for o in src] == [k for k in order if k in SAVED]
    for value, text, title in src:
        k = by_key[value]
        assert text.startswith(k["label"]) and title == k["description"], (value, text, title)
    # the analysis menu: the state-feedback kinds, in the API's order; a designed one first
    an = pg.evaluate(_OPTIONS, "an-controller")
    state_feedback = [k for k in kinds if k["family"] == "state_feedback"]
    assert an == [[k["key"], k["label"], k["description"]] for k in state_feedback]
    assert pg.input_value("#an-controller") == next(
        k["key"] for k in state_feedback if k["key"] != "passive"
    )
    # the step comparison: each designed kind's curves in its colour, its row under its label
    _step_drawn(pg)
    for key in ("passive", "fsfb", "lqr"):
        k = by_key[key]
        colours = pg.evaluate(_STEP_TRACES, k["label"])
        assert colours and set(colours) == {k["colour"]}, (key, colours)
        row = pg.locator(f"#metrics-table tr[data-kind={key}] td").first.inner_text()
        assert row == k["label"]


def test_selects_traces_and_rows_follow_the_api(page: PageWatch, live_server: str) -> None:
    kinds = _kinds(live_server)
    assert [k["key"] for k in kinds][:4] == ["passive", "fsfb", "lqr", "ga_lqr"]
    _check_page_follows(page.page, kinds)
    requests = [r for r in page.requests if r.endswith("/api/controller-kinds")]
    assert len(requests) == 1  # asked for once, at start
    assert page.console_errors == [] and page.server_errors == []


def test_a_changed_answer_changes_the_page(browser: Any, live_server: str) -> None:
    """Labels, colours, order and descriptions served to the page are the ones it shows."""
    kinds = copy.deepcopy(_kinds(live_server))
    by_key = {k["key"]: k for k in kinds}
    by_key["lqr"].update(label="LQR (the API's)", colour="#123456", description="from the test")
    by_key["fsfb"].update(label="pole placement", colour="#654321")
    by_key["passive"]["colour"] = "#abcdef"
    by_key["lqg"]["label"] = "Kalman + LQR"
    # the API's order is the page's: LQR before FSFB
    i, j = kinds.index(by_key["fsfb"]), kinds.index(by_key["lqr"])
    kinds[i], kinds[j] = kinds[j], kinds[i]
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        pg = ctx.new_page()
        watch = PageWatch(pg)
        pg.route(
            "**/api/controller-kinds",
            lambda route: route.fulfill(
                status=200, content_type="application/json", body=json.dumps({"kinds": kinds})
            ),
        )
        pg.goto(live_server + "/")
        pg.wait_for_selector("body[data-ready=true]", timeout=30_000)
        _check_page_follows(pg, kinds)
        assert [o[0] for o in pg.evaluate(_OPTIONS, "design-source")][:2] == ["lqr", "fsfb"]
        assert "Kalman + LQR (output feedback)" in [
            o[1] for o in pg.evaluate(_OPTIONS, "design-source")
        ]
        assert watch.console_errors == [] and watch.server_errors == []
    finally:
        ctx.close()


def test_an_unreachable_api_at_start_is_said(browser: Any, live_server: str) -> None:
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        pg = ctx.new_page()
        pg.route("**/api/controller-kinds", lambda route: route.abort("connectionrefused"))
        pg.goto(live_server + "/")
        banner = pg.locator("#banner")
        banner.wait_for(state="visible", timeout=30_000)
        text = banner.inner_text()
        assert "Cannot load the controller kinds from the API" in text, text
        assert "cannot reach the server" in text, text
        assert pg.evaluate("document.body.dataset.ready") is None  # nothing half-built is offered
        assert pg.evaluate(_OPTIONS, "design-source") == []
    finally:
        ctx.close()
