"""Coupled axial-torsional drill-string model (numpy and scipy only)."""
