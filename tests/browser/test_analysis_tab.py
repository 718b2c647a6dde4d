"""The Analysis tab runs every study in the browser without an error."""

from __future__ import annotations

import pytest

from .conftest import PageWatch

pytestmark = pytest.mark.timeout(180)


def test_every_study_runs_and_draws(page: PageWatch) -> None:
    pg = page.page
    pg.click("button[data-tab=analysis]")
    for button, plot in (
        ("an-freq-run", "plot-freq"),
        ("an-sens-run", "plot-tornado"),
        ("an-mc-run", "plot-mc"),
        ("an-comfort-run", "plot-comfort"),
    ):
        pg.locator(f"#{button}").scroll_into_view_if_needed()
        pg.click(f"#{button}")
        pg.wait_for_function(f"!document.getElementById('{button}').disabled", timeout=90_000)
        assert pg.evaluate(f"(document.getElementById('{plot}').data || []).length") > 0, plot
    pg.locator("#an-sat-run").scroll_into_view_if_needed()
    pg.click("#an-sat-run")
    pg.wait_for_function("!document.getElementById('an-sat-run').disabled", timeout=60_000)
    assert "limited to 5000 N" in pg.inner_text("#an-sat-table")
    assert "stable" in pg.inner_text("#an-mc-summary")
    assert "ISO 2631 band" in pg.inner_text("#an-comfort-table")
    for err in ("an-sens-error", "an-mc-error", "an-comfort-error", "an-sat-error"):
        assert not pg.is_visible(f"#{err}"), pg.inner_text(f"#{err}")
    assert page.console_errors == []
    # a bad input is refused where it belongs, the page keeps working
    pg.fill("#an-sens-changes", "-150")
    pg.click("#an-sens-run")
    pg.locator("#an-sens-error").wait_for(state="visible")
    assert "changes" in pg.inner_text("#an-sens-error")
    # Chromium logs the 4xx answer itself as "Failed to load resource"; nothing else
    others = [e for e in page.console_errors if "status of 422" not in e]
    assert page.server_errors == [] and others == []
