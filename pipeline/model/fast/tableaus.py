"""Coefficients of the compiled integrators.

Dormand–Prince 5(4) with its order-4 dense output (Hairer, Nørsett & Wanner,
*Solving ODEs I*, §II.5–6). ROS34PW2 (Rang & Angermann, BIT 45, 2005): an
L-stable, stiffly accurate Rosenbrock–W method of order 3 with an embedded
order-2 solution, given in its (α, Γ, b, b̂) form and transformed here to the
form that needs no Jacobian–vector products (Hairer & Wanner, *Solving ODEs II*,
§IV.7): ``(1/(hγ) − J) u_i = f(t + α_i h, y + Σ a_ij u_j) + Σ c_ij u_j / h + γ_i h f_t``.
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
