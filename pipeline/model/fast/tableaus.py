"""Coefficients of the compiled integrators.

Dormand–Prince 5(4) with its order-4 dense output (Hairer, Nørsett & Wanner,
*Solving ODEs I*, §II.5–6). ROS34PW2 (Rang & Angermann, BIT 45, 2005): an
L-stable, stiffly accurate Rosenbrock–W method of order 3 with an embedded
order-2 solution, given in its (α, Γ, b, b̂) form and transformed here to the
form that needs no Jacobian–vector products (Hairer & Wanner, *Solving ODEs II*,
§IV.7): ``(1/(hγ) − J) u_i = f(t + α_i h, y + Σ a_ij u_j) + Σ c_ij u_j / h + γ_i h f_t``.
RODAS4 (Hairer & Wanner, *Solving ODEs II*, §VI.4, the coefficients of rodas.f) is given
in that form directly.
"""

from __future__ import annotations

import numpy as np

DOPRI5: dict[str, np.ndarray] = {
    "c": np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0]),
    "a": np.array(
        [
            [0, 0, 0, 0, 0, 0, 0],
            [1 / 5, 0, 0, 0, 0, 0, 0],
            [3 / 40, 9 / 40, 0, 0, 0, 0, 0],
            [44 / 45, -56 / 15, 32 / 9, 0, 0, 0, 0],
            [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0, 0],
            [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0, 0],
            [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0],
        ],
        dtype=float,
    ),
    "b": np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0]),
    # b − b̂: the embedded error estimate.
    "e": np.array([71 / 57600, 0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40]),
    "dense": np.array(
        [
            -12715105075 / 11282082432,
            0,
            87487479700 / 32700410799,
            -10690763975 / 1880347072,
            701980252875 / 199316789632,
            -1453857185 / 822651844,
            69997945 / 29380423,
        ]
    ),
}


def _rosenbrock_transformed(
    gamma: float, alpha: np.ndarray, gamma_off: np.ndarray, b: np.ndarray, b_hat: np.ndarray
) -> dict[str, np.ndarray]:
    stages = b.size
    full_gamma = gamma_off + gamma * np.eye(stages)
    inverse = np.linalg.inv(full_gamma)
    return {
        "gamma": np.array([gamma]),
        "alpha": alpha.sum(axis=1),
        "gamma_sum": full_gamma.sum(axis=1),
        "a": alpha @ inverse,
        "c": np.diag(np.full(stages, 1.0 / gamma)) - inverse,
        "m": b @ inverse,
        "e": (b - b_hat) @ inverse,
    }


ROS34PW2 = _rosenbrock_transformed(
    gamma=4.3586652150845900e-01,
    alpha=np.array(
        [
            [0, 0, 0, 0],
            [8.7173304301691801e-01, 0, 0, 0],
            [8.4457060015369423e-01, -1.1299064236484185e-01, 0, 0],
            [0, 0, 1, 0],
        ],
        dtype=float,
    ),
    gamma_off=np.array(
        [
            [0, 0, 0, 0],
            [-8.7173304301691801e-01, 0, 0, 0],
            [-9.0338057013044082e-01, 5.4180672388095326e-02, 0, 0],
            [2.4212380706095346e-01, -1.2232505839045147e00, 5.4526025533510214e-01, 0],
        ],
        dtype=float,
    ),
    b=np.array(
        [
            2.4212380706095346e-01,
            -1.2232505839045147e00,
            1.5452602553351020e00,
            4.3586652150845900e-01,
        ]
    ),
    b_hat=np.array([3.7810903145819369e-01, -9.6042292212423178e-02, 0.5, 2.1793326075422950e-01]),
)


def _rodas4() -> dict[str, np.ndarray]:
    """RODAS4 (Hairer & Wanner, rodas.f METH = 1) in the transformed form, 6 stages.

    Stiffly accurate: the last two stages sit at ``t + h`` and build on the previous
    stage's point, so ``y_new`` is the last stage's point plus its increment and the
    embedded (order-3) solution the point before: the error is the last increment.
    """
    a = np.zeros((6, 6))
    a[1, 0] = 1.544
    a[2, :2] = 0.9466785280815826, 0.2557011698983284
    a[3, :3] = 3.314825187068521, 2.896124015972201, 0.9986419139977817
    a[4, :4] = 1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950
    a[5, :4] = a[4, :4]
    a[5, 4] = 1.0
    c = np.zeros((6, 6))
    c[1, 0] = -5.6688
    c[2, :2] = -2.430093356833875, -0.2063599157091915
    c[3, :3] = -0.1073529058151375, -9.594562251023355, -20.47028614809616
    c[4, :4] = 7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160
    c[5, :5] = (
        8.083246795921522,
        -7.981132988064893,
        -31.52159432874371,
        16.31930543123136,
        -6.058818238834054,
    )
    m = np.r_[a[4, :4], 1.0, 1.0]
    return {
        "gamma": np.array([0.25]),
        "alpha": np.array([0.0, 0.386, 0.21, 0.63, 1.0, 1.0]),
        "gamma_sum": np.array([0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0.0, 0.0]),
        "a": a,
        "c": c,
        "m": m,
        "e": np.r_[np.zeros(5), 1.0],
    }


RODAS4 = _rodas4()

#: The Rosenbrock tableaus by the name ``methods.Integrator.tableau`` gives.
ROSENBROCK_TABLEAUS: dict[str, dict[str, np.ndarray]] = {"RODAS4": RODAS4, "ROS34PW2": ROS34PW2}


def rosenbrock_arguments(name: str) -> tuple[np.ndarray | float, ...]:
    """The tableau arguments of ``integrators.rosenbrock``: a, c, α, γ_i, m, e, γ."""
    tab = ROSENBROCK_TABLEAUS[name]
    return (
        tab["a"],
        tab["c"],
        tab["alpha"],
        tab["gamma_sum"],
        tab["m"],
        tab["e"],
        float(tab["gamma"][0]),
    )
