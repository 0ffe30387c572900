"""Data and selection: a study's stored results as the report reads them, and the choices
made from them (map pairs, panels, representative runs, cells of a map, Sobol indices)."""
