"""``python -m pipeline.model.fast``: compile every kernel into numba's cache (``make venv``)."""

from pipeline.model.fast.cache import main

main()
