"""Prefect tasks: thin, cached wrappers around one collabot stage each."""
