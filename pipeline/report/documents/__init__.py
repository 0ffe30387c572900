"""Documents that are not a study's report: the results index, the comparison of two studies,
the reference experiments' figures and tables, and the validation page."""
