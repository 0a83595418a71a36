"""Plots and reports: figures written to files (matplotlib, no screen needed)."""
