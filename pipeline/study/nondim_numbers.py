"""Aarsnes & van de Wouw's non-dimensional numbers and the model's parameters, both ways.

Aarsnes & van de Wouw ("Axial and torsional self-excited vibrations of a
distributed drill-string", J. Sound Vib. 2019) write the distributed string with
the RGD bit law in units built from the string and the bit (docs/model.md,
"Non-dimensional numbers"):

- time in torsional travel times ``t* = L / c_t``;
- bit angle in blade spacings ``2π / n``, so angular speed in ``Ω* = 2π / (n t*)``
  (a non-dimensional speed ``Ω0`` means ``Ω0`` blade passages per travel time, and
  the blade-passage delay is ``1 / Ω0``);
- torque in ``T* = Z_t Ω*`` (``Z_t = J √(G ρ)``, the pipe's torsional impedance);
- axial speed in ``V* = 2 T* / (a² ε n t*)``, chosen so that the cutting torque is
  the non-dimensional depth of cut (``T_c = d``); depth of cut per blade in ``V* t*``;
- axial force in ``N* = c̄ Z_a V*`` (``Z_a = A √(E ρ)``), which makes the axial
  force the wave equations' strain variable.

The numbers are then

    c̄ = c_a / c_t = √(E / G)            K_a = a ζ ε n t* / (c̄ Z_a)    (W_c = K_a d)
    W_f = a l σ / N*                     β = ½ μ γ a N* / T*           (T_f = β W_f)
    η_t = exp(−k_t), k_t = c_t' t* / (ρ J)   (c_t' the torsional drag per metre)
    η_a = ±exp(−k_a), k_a = c_a' t* / (ρ A)  (+: prescribed feed, −: hook load)
    Ω0 = Ω / Ω*      V0 = V_feed / V*      W0 = WOB / N* − W_f

Going back, each number sets one parameter and the others come from a base set:
c̄ the shear modulus, η the viscous drags (and the sign of η_a the axial top),
K_a the cutting inclination ζ, W_f the wear flat l, β the friction μ, Ω0 the
top speed, V0 the feed rate, W0 the WOB. The string's geometry, density, Young's
modulus, the bit radius, blades, ε, σ and γ stay as the base has them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from pipeline.errors import ParameterError
from pipeline.model.parameters import RPM_TO_RAD_S, ModelParams

#: The non-dimensional numbers, in the order their code lists them (short names).
NUMBERS = ("c_bar", "eta_a", "eta_t", "k_a", "beta", "w_f", "omega0", "v0", "w0")
#: Numbers that set the scales of the others: one value per study (not an axis).
SCALE_NUMBERS = ("c_bar", "eta_a", "eta_t", "w_f")
#: Column prefix of the numbers in a study's rows (``nondim.omega0``).
PREFIX = "nondim."


@dataclass(frozen=True)
class Scales:
    """The units of the non-dimensional model for one string and bit."""

    time_s: float  #: t* = L / c_t [s]
    speed_rad_s: float  #: Ω* = 2π / (n t*) [rad/s]
    torque_n_m: float  #: T* = Z_t Ω* [N m]
    velocity_m_s: float  #: V* = 2 T* / (a² ε n t*) [m/s]
    force_n: float  #: N* = c̄ Z_a V* [N]
    c_bar: float  #: c_a / c_t [-]


def scales(params: ModelParams) -> Scales:
    """The units :mod:`pipeline.study.nondim_numbers` measures ``params`` in."""
    s, bit, rock = params.string, params.bit, params.rock
    rho = s.density_kg_m3
    c_t = math.sqrt(s.shear_modulus_pa / rho)
    c_bar = math.sqrt(s.youngs_modulus_pa / s.shear_modulus_pa)
    z_t = s.polar_moment_m4 * math.sqrt(s.shear_modulus_pa * rho)
    z_a = s.area_m2 * math.sqrt(s.youngs_modulus_pa * rho)
    a = 0.5 * bit.diameter_m
    n = bit.blades
    t = s.length_m / c_t
    omega = 2.0 * math.pi / (n * t)
    torque = z_t * omega
    velocity = 2.0 * torque / (a * a * rock.intrinsic_energy_pa * n * t)
    return Scales(t, omega, torque, velocity, c_bar * z_a * velocity, c_bar)


def to_nondim(params: ModelParams) -> dict[str, float]:
    """The non-dimensional numbers of ``params`` (keys :data:`NUMBERS`).

    ``v0`` is the top feed rate under ``top_drive.axial = "feed"`` and ``w0`` the
    WOB beyond the contact force under ``hook_load``; the other is NaN.
    """
    sc = scales(params)
    s, bit, rock, td = params.string, params.bit, params.rock, params.top_drive
    a = 0.5 * bit.diameter_m
    rho = s.density_kg_m3
    z_a = s.area_m2 * math.sqrt(s.youngs_modulus_pa * rho)
    k_a = s.viscous_damping_axial * sc.time_s / (rho * s.area_m2)
    k_t = s.viscous_damping_torsional * sc.time_s / (rho * s.polar_moment_m4)
    feed = td.axial == "feed"
    w_f = a * bit.wear_flat_m * rock.contact_stress_pa / sc.force_n
    return {
        "c_bar": sc.c_bar,
        "eta_a": math.exp(-k_a) * (1.0 if feed else -1.0),
        "eta_t": math.exp(-k_t),
        "k_a": a * rock.cutting_inclination * rock.intrinsic_energy_pa * bit.blades
        * sc.time_s / (sc.c_bar * z_a),
        "beta": 0.5 * bit.friction * bit.geometry * a * sc.force_n / sc.torque_n_m,
        "w_f": w_f,
        "omega0": td.target_rpm * RPM_TO_RAD_S / sc.speed_rad_s,
        "v0": td.feed_rate_m_h / 3600.0 / sc.velocity_m_s if feed else math.nan,
        "w0": rock.wob_n / sc.force_n - w_f if not feed else math.nan,
    }  # fmt: skip


def from_nondim(base: ModelParams, numbers: Mapping[str, float]) -> dict[str, float | str]:
    """Dotted-name overrides that give ``base`` the non-dimensional ``numbers``.

    ``numbers`` holds :data:`NUMBERS` by their short names: all of them except
    that ``v0`` goes with ``eta_a > 0`` (prescribed feed) and ``w0`` with
    ``eta_a < 0`` (hook load). The overrides also select the reference model:
    ``bit.law = rgd`` and a prescribed top speed. Raises
    :class:`~pipeline.errors.ParameterError` naming the number that is missing
    or out of range.
    """
    numbers = dict(numbers)
    unknown = sorted(set(numbers) - set(NUMBERS))
    if unknown:
        raise ParameterError(
            f"unknown non-dimensional number `{PREFIX}{unknown[0]}`; "
            f"allowed: {', '.join(PREFIX + n for n in NUMBERS)}"
        )
    eta_a = numbers.get("eta_a")
    axial_number = "v0" if eta_a is None or eta_a > 0 else "w0"
    other = "w0" if axial_number == "v0" else "v0"
    needed = [n for n in NUMBERS if n != other]
    missing = [n for n in needed if n not in numbers]
    if missing:
        raise ParameterError(
            f"`{PREFIX}{missing[0]}` is missing: the non-dimensional front end needs "
            + ", ".join(PREFIX + n for n in needed)
        )
    if other in numbers:
        raise ParameterError(
            f"`{PREFIX}{other}` does not go with {PREFIX}eta_a = {eta_a!r}: a positive eta_a "
            f"prescribes the feed ({PREFIX}v0), a negative one the hook load ({PREFIX}w0)"
        )
    _check(numbers, "c_bar", numbers["c_bar"] > 0, "a number > 0")
    _check(numbers, "eta_a", 0 < abs(numbers["eta_a"]) <= 1, "in [-1, 0) or (0, 1]")
    _check(numbers, "eta_t", 0 < numbers["eta_t"] <= 1, "in (0, 1]")
    for name in ("k_a", "omega0"):
        _check(numbers, name, numbers[name] > 0, "a number > 0")
    for name in ("beta", "w_f", axial_number):
        _check(numbers, name, numbers[name] >= 0, "a number >= 0")

    s = base.string
    shear = s.youngs_modulus_pa / numbers["c_bar"] ** 2
    scaled = base.with_overrides({"string.shear_modulus_pa": shear})
    sc = scales(scaled)
    bit, rock = scaled.bit, scaled.rock
    a = 0.5 * bit.diameter_m
    rho = s.density_kg_m3
    z_a = s.area_m2 * math.sqrt(s.youngs_modulus_pa * rho)
    k_a = -math.log(abs(numbers["eta_a"]))
    k_t = -math.log(numbers["eta_t"])
    feed = numbers["eta_a"] > 0
    overrides: dict[str, float | str] = {
        "bit.law": "rgd",
        "top_drive.controller": "prescribed",
        "top_drive.axial": "feed" if feed else "hook_load",
        "string.shear_modulus_pa": shear,
        "string.viscous_damping_axial": k_a * rho * s.area_m2 / sc.time_s,
        "string.viscous_damping_torsional": k_t * rho * s.polar_moment_m4 / sc.time_s,
        "rock.cutting_inclination": numbers["k_a"] * sc.c_bar * z_a
        / (a * rock.intrinsic_energy_pa * bit.blades * sc.time_s),
        "bit.wear_flat_m": numbers["w_f"] * sc.force_n / (a * rock.contact_stress_pa),
        "bit.friction": 2.0 * numbers["beta"] * sc.torque_n_m / (bit.geometry * a * sc.force_n),
        "top_drive.target_rpm": numbers["omega0"] * sc.speed_rad_s / RPM_TO_RAD_S,
    }  # fmt: skip
    if feed:
        overrides["top_drive.feed_rate_m_h"] = numbers["v0"] * sc.velocity_m_s * 3600.0
    else:
        overrides["rock.wob_kn"] = (numbers["w_f"] + numbers["w0"]) * sc.force_n / 1e3
    return overrides


def _check(numbers: Mapping[str, float], name: str, ok: bool, allowed: str) -> None:
    if not (ok and math.isfinite(numbers[name])):
        raise ParameterError(f"`{PREFIX}{name}` must be {allowed}, got {numbers[name]!r}")
