"""Prefect flows: compose the tasks into jobs; entrypoints for deployments."""
