"""The registry of integration methods: one row per ``simulation.method`` value.

Each method declares what a user and the method choice need to know: its order and
that of its error estimate, its stages, its stability, and where its code lives.
Nothing here imports numba or scipy, so validating a study never loads a solver.
Adding a method is one row here (fields by name) plus its code: a compiled kernel in
:mod:`pipeline.model.fast.integrators` (with a tableau when it is a Rosenbrock
method) or a scipy ``OdeSolver``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, kw_only=True)
class Integrator:
    """One integration method (its fields named in every row)."""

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
    #: scipy: the analytic Jacobian it is given, ``sparse`` or ``dense`` ("": none, it
    #: needs none or estimates its own)
    jacobian: str = ""

    @property
    def startup_order(self) -> int:
        """Exponent base of Hairer's initial step guess: the error estimate's order + 1."""
        return self.error_order + 1


INTEGRATORS: dict[str, Integrator] = {
    row.name: row
    for row in (
        Integrator(
            name="fast-rk",
            compiled=True,
            order=5,
            error_order=4,
            stages=6,
            l_stable=False,
            dense_order=4,
            kernel="dopri5",
            summary="Dormand–Prince 5(4), FSAL, PI step control; the non-stiff default",
        ),
        Integrator(
            name="fast-rosenbrock",
            compiled=True,
            order=4,
            error_order=3,
            stages=6,
            l_stable=True,
            dense_order=3,
            kernel="rosenbrock",
            tableau="RODAS4",
            summary="RODAS4 (Hairer & Wanner), stiffly accurate, exact O(N) Jacobian "
            "solves, predictive step control; the stiff default",
        ),
        Integrator(
            name="fast-ros34pw2",
            compiled=True,
            order=3,
            error_order=2,
            stages=4,
            l_stable=True,
            dense_order=3,
            kernel="rosenbrock",
            tableau="ROS34PW2",
            summary="ROS34PW2 (Rang & Angermann), a W-method of order 3",
        ),
        Integrator(
            name="BDF",
            compiled=False,
            order=5,
            error_order=4,
            stages=0,
            l_stable=False,
            dense_order=5,
            kernel="BDF",
            summary="scipy's variable-order BDF (orders 1–5), sparse Jacobian",
            jacobian="sparse",
        ),
        Integrator(
            name="LSODA",
            compiled=False,
            order=12,
            error_order=11,
            stages=0,
            l_stable=False,
            dense_order=12,
            kernel="LSODA",
            summary="scipy's LSODA (Adams / BDF switching), dense Jacobian",
            jacobian="dense",
        ),
        Integrator(
            name="Radau",
            compiled=False,
            order=5,
            error_order=3,
            stages=3,
            l_stable=True,
            dense_order=3,
            kernel="Radau",
            summary="scipy's Radau IIA, order 5, sparse Jacobian",
            jacobian="sparse",
        ),
        Integrator(
            name="RK45",
            compiled=False,
            order=5,
            error_order=4,
            stages=6,
            l_stable=False,
            dense_order=4,
            kernel="RK45",
            summary="scipy's Dormand–Prince 5(4)",
        ),
        Integrator(
            name="DOP853",
            compiled=False,
            order=8,
            error_order=5,
            stages=12,
            l_stable=False,
            dense_order=7,
            kernel="DOP853",
            summary="scipy's Dormand–Prince 8(5,3), the accuracy reference",
        ),
    )
}

#: ``simulation.method`` values served by the compiled path; ``fast`` picks one of them.
FAST_METHODS: tuple[str, ...] = ("fast", *(n for n, m in INTEGRATORS.items() if m.compiled))
#: ``simulation.method`` values served by scipy.
SCIPY_METHODS: tuple[str, ...] = tuple(n for n, m in INTEGRATORS.items() if not m.compiled)
#: Compiled methods without a Jacobian solve (explicit): refused under the stiff RGD law.
EXPLICIT_FAST_METHODS: tuple[str, ...] = tuple(
    n for n, m in INTEGRATORS.items() if m.compiled and not m.tableau
)
