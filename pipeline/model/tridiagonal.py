"""Symmetric tridiagonal matrices: the structure of every assembled block of a 1-D mesh."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class Tridiagonal:
    """Symmetric tridiagonal matrix stored by its diagonal (n,) and off-diagonal (n - 1,)."""

    diag: np.ndarray
    off: np.ndarray

    @property
    def size(self) -> int:
        return self.diag.shape[0]

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """``A @ x`` for x of shape (n,) or (n, k), in O(n)."""
        y = self.diag.reshape(-1, *([1] * (x.ndim - 1))) * x
        off = self.off.reshape(-1, *([1] * (x.ndim - 1)))
        y[:-1] += off * x[1:]
        y[1:] += off * x[:-1]
        return y

    def scaled_sum(self, a: float, other: Tridiagonal, b: float) -> Tridiagonal:
        """``a · self + b · other``."""
        return Tridiagonal(a * self.diag + b * other.diag, a * self.off + b * other.off)

    def leading(self, n: int) -> Tridiagonal:
        """The leading n × n block (drops trailing rows and columns)."""
        return Tridiagonal(self.diag[:n].copy(), self.off[: n - 1].copy())

    def to_sparse(self) -> sp.csc_matrix:
        return sp.diags([self.off, self.diag, self.off], [-1, 0, 1], format="csc")

    def to_dense(self) -> np.ndarray:
        return self.to_sparse().toarray()


def assemble_tridiagonal(element_matrices: np.ndarray) -> Tridiagonal:
    """Assemble 2 × 2 element matrices of consecutive elements (shape (N, 2, 2)) on N + 1 nodes."""
    n_elements = element_matrices.shape[0]
    diag = np.zeros(n_elements + 1)
    diag[:-1] += element_matrices[:, 0, 0]
    diag[1:] += element_matrices[:, 1, 1]
    off = element_matrices[:, 0, 1].copy()
    return Tridiagonal(diag, off)
