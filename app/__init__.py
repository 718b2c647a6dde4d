"""Suspension Studio web service: FastAPI app, settings and command line."""
