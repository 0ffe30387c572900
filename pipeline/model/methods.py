"""The registry of integration methods: one row per ``simulation.method`` value.

Each method declares what a user and the method choice need to know: its order and
that of its error estimate, its stages, its stability, and where its code lives.
Nothing here imports numba or scipy, so validating a study never loads a solver.
Adding a method is one row here plus its code: a compiled kernel in
:mod:`pipeline.model.fast.integrators` (with a tableau when it is a Rosenbrock
method) or a scipy ``OdeSolver``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Integrator:
    """One integration method."""

    name: str  #: the ``simulation.method`` value
    compiled: bool  #: numba kernel (True) or scipy's ``solve_ivp`` family (False)
    order: int  #: order of the propagated solution (the highest, if it varies)
    error_order: int  #: order of the embedded solution that estimates the error
    stages: int  #: right-hand sides per step (compiled) or 0 where it varies
    l_stable: bool  #: damps infinitely stiff modes in one step
    dense_order: int  #: order of the interpolant that gives the output samples
    kernel: str  #: compiled: kernel in ``fast.integrators``; scipy: the ``OdeSolver`` class
    tableau: str = ""  #: a Rosenbrock kernel's coefficients in ``fast.tableaus``
    summary: str = ""

    @property
    def startup_order(self) -> int:
        """Exponent base of Hairer's initial step guess: the error estimate's order + 1."""
        return self.error_order + 1


INTEGRATORS: dict[str, Integrator] = {
    row.name: row
    for row in (
        Integrator(
            "fast-rk",
            True,
            5,
            4,
            6,
            False,
            4,
            "dopri5",
            summary="Dormand–Prince 5(4), FSAL, PI step control; the non-stiff default",
        ),
        Integrator(
            "fast-rosenbrock",
            True,
            4,
            3,
            6,
            True,
            3,
            "rosenbrock",
            "RODAS4",
            summary="RODAS4 (Hairer & Wanner), stiffly accurate, exact O(N) Jacobian "
            "solves, predictive step control; the stiff default",
        ),
        Integrator(
            "fast-ros34pw2",
            True,
            3,
            2,
            4,
            True,
            3,
            "rosenbrock",
            "ROS34PW2",
            summary="ROS34PW2 (Rang & Angermann), a W-method of order 3",
        ),
        Integrator(
            "BDF",
            False,
            5,
            4,
            0,
            False,
            5,
            "BDF",
            summary="scipy's variable-order BDF (orders 1–5), sparse Jacobian",
        ),
        Integrator(
            "LSODA",
            False,
            12,
            11,
            0,
            False,
            12,
            "LSODA",
            summary="scipy's LSODA (Adams / BDF switching), dense Jacobian",
        ),
        Integrator(
            "Radau",
            False,
            5,
            3,
            3,
            True,
            3,
            "Radau",
            summary="scipy's Radau IIA, order 5, sparse Jacobian",
        ),
        Integrator("RK45", False, 5, 4, 6, False, 4, "RK45", summary="scipy's Dormand–Prince 5(4)"),
        Integrator(
            "DOP853",
            False,
            8,
            5,
            12,
            False,
            7,
            "DOP853",
            summary="scipy's Dormand–Prince 8(5,3), the accuracy reference",
        ),
    )
}

#: ``simulation.method`` values served by the compiled path; ``fast`` picks one of them.
FAST_METHODS: tuple[str, ...] = ("fast", *(n for n, m in INTEGRATORS.items() if m.compiled))
#: ``simulation.method`` values served by scipy.
SCIPY_METHODS: tuple[str, ...] = tuple(n for n, m in INTEGRATORS.items() if not m.compiled)
