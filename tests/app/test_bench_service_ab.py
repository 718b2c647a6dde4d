"""bench.service_ab: two servers answer alternately and each gets its own figures.

Runs the benchmark's own functions against two servers of this tree (a fresh
machine has no other checkout); speed is not asserted, only that every kind
of request is answered by both and the ratios are the medians' quotients.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from bench.service_ab import HERE, REQUESTS, _serve, paired


@pytest.mark.timeout(300)
def test_each_request_kind_alternates_between_two_servers(tmp_path: Path) -> None:
    tmp = str(tmp_path)
    procs, ports = [], {}
    try:
        for name in ("here", "base"):
            proc, ports[name] = _serve(HERE, tmp)
            procs.append(proc)
        for kind, request in REQUESTS.items():
            out = paired(ports, request, 4)
            assert out["n"] == 4, kind
            assert out["here_p50_ms"] > 0 and out["base_p50_ms"] > 0, kind
            ratio = out["base_p50_ms"] / out["here_p50_ms"]
            assert out["ratio_base_over_here"] == pytest.approx(ratio, rel=1e-12), kind
            assert out["paired_ratio_median"] > 0, kind
    finally:
        for proc in procs:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=30)
