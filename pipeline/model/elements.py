"""Two-node linear bar elements, used for both axial and torsional fields."""

from __future__ import annotations

import numpy as np


def element_stiffness(rigidity: float, length_m: float) -> np.ndarray:
    """Stiffness of a two-node bar, ``rigidity / h · [[1, -1], [-1, 1]]``.

    Parameters
    ----------
    rigidity : EA [N] for the axial field or GJ [N m²] for torsion.
    length_m : element length h [m].
    """
    return rigidity / length_m * np.array([[1.0, -1.0], [-1.0, 1.0]])


def element_mass(inertia_per_length: float, length_m: float, lumped: bool = False) -> np.ndarray:
    """Mass of a two-node bar: consistent ``m h / 6 · [[2, 1], [1, 2]]`` or lumped ``m h / 2 · I``.

    Parameters
    ----------
    inertia_per_length : ρA [kg/m] for the axial field or ρJ [kg m] for torsion.
    length_m : element length h [m].
    lumped : diagonal (row-sum) mass instead of the consistent one.
    """
    total = inertia_per_length * length_m
    if lumped:
        return total / 2.0 * np.eye(2)
    return total / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])


def element_gravity_load(weight_per_length_n_m: float, length_m: float) -> np.ndarray:
    """Consistent nodal load of a uniform distributed weight: ``w h / 2`` on each node [N]."""
    return np.full(2, weight_per_length_n_m * length_m / 2.0)


def element_stiffnesses(rigidity: np.ndarray, lengths_m: np.ndarray) -> np.ndarray:
    """:func:`element_stiffness` of N elements at once, shape (N, 2, 2) (the same numbers)."""
    k = np.asarray(rigidity, dtype=float) / np.asarray(lengths_m, dtype=float)
    return k[:, None, None] * np.array([[1.0, -1.0], [-1.0, 1.0]])


def element_masses(
    inertia_per_length: np.ndarray, lengths_m: np.ndarray, lumped: bool = False
) -> np.ndarray:
    """:func:`element_mass` of N elements at once, shape (N, 2, 2) (the same numbers)."""
    total = np.asarray(inertia_per_length, dtype=float) * np.asarray(lengths_m, dtype=float)
    if lumped:
        return (total / 2.0)[:, None, None] * np.eye(2)
    return (total / 6.0)[:, None, None] * np.array([[2.0, 1.0], [1.0, 2.0]])
