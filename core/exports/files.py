"""A design exported as files: a python-control script, a MATLAB script, C99 or JSON."""

from __future__ import annotations

import json

from core.exports.c import c_sources
from core.exports.description import (
    DesignDescription,
    ExportError,
    ExportFormat,
    design_json,
    engine_metrics,
    identifier,
)
from core.exports.matlab import matlab_script
from core.exports.python import python_script

__all__ = ["export_design"]


def export_design(desc: DesignDescription, fmt: ExportFormat) -> dict[str, str]:
    """Export a design: ``{file name: text}``.

    Parameters
    ----------
    desc : DesignDescription
    fmt : {"python", "matlab", "c", "json"}
        ``"c"`` needs a discrete controller or a static gain (both run at a
        sample rate; a static gain is exported with ``dt`` of the grid).

    Raises
    ------
    ExportError
        Unknown format, or C code of a continuous dynamic controller
        (discretise it first with :func:`core.output_feedback.discrete.design_discrete`).
    """
    base = identifier(desc.name)
    if fmt == "json":
        return {f"{base}.json": json.dumps(design_json(desc), indent=2, allow_nan=False)}
    if fmt == "python":
        return {f"{base}.py": python_script(desc, engine_metrics(desc))}
    if fmt == "matlab":
        return {f"{base}.m": matlab_script(desc)}
    if fmt == "c":
        return c_sources(desc)
    raise ExportError(f"format must be one of python, matlab, c, json; got {fmt!r}")
