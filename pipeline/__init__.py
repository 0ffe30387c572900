"""Drill-string vibration simulator and parametric-study pipeline."""
