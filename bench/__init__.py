"""Benchmarks of the compiled integration path against the reference one (``python -m bench``)."""
