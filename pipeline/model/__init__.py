"""Coupled axial-torsional drill-string model: pure functions of arrays on numpy and scipy, and
the compiled integration path (``model/fast``) on numba; no I/O, nothing else of the package."""
