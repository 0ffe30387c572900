"""Figures: the one style, axis and colour scales, and every drawing of a study's report."""
