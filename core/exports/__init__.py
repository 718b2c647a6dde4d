"""A design as files: its self-contained description (JSON), a python-control script,
a MATLAB script, C99; and a saved design's export.

This is the package's public face: other packages and the service import from here
(the import-linter contracts in pyproject.toml check it).
"""

from __future__ import annotations

from core.exports.c import (
    c_sources,
)
from core.exports.description import (
    FORMAT_VERSION,
    ControllerMatrices,
    DesignDescription,
    ExportError,
    ExportFormat,
    build_measurement,
    describe,
    description_from_json,
    description_model,
    design_json,
    engine_metrics,
    identifier,
)
from core.exports.files import (
    export_design,
)
from core.exports.matlab import (
    matlab_script,
)
from core.exports.python import (
    python_script,
)
from core.exports.saved import (
    DESIGN_SCENARIO,
    describe_saved,
    rebuild_controller,
)

__all__ = [
    "DESIGN_SCENARIO",
    "FORMAT_VERSION",
    "ControllerMatrices",
    "DesignDescription",
    "ExportError",
    "ExportFormat",
    "build_measurement",
    "c_sources",
    "describe",
    "describe_saved",
    "description_from_json",
    "description_model",
    "design_json",
    "engine_metrics",
    "export_design",
    "identifier",
    "matlab_script",
    "python_script",
    "rebuild_controller",
]
