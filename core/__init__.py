"""Suspension Studio numerical engine.

Pure numerics: no web, no files, no global state. Everything the dashboard
and the API show is computed here.
"""

__version__ = "0.1.0"
