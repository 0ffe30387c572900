"""Pages per study kind: which figure sections and tables a grid, sweep, optimization,
sensitivity or stability study adds."""
