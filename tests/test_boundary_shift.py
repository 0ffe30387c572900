"""How a real string moves the linear boundary: the words, and the reference it is set against."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.execution.linear_maps import reference_string_overrides
from pipeline.report.words.boundary_shift import boundary_crossings, shift_sentence


def test_crossings_interpolate_the_sign_change() -> None:
    """g = wob − 95 sampled at 90, 100: the zero at 95 exactly."""
    values = np.array([80.0, 90.0, 100.0, 110.0])
    assert boundary_crossings(values, values - 95.0) == [pytest.approx(95.0)]


def test_a_lower_boundary_is_reported_as_a_shift_down() -> None:
    """Growth = WOB − b(Ω): b = 60 + 0.1 Ω for the string, 100 + 0.1 Ω for the reference:
    the boundary lies 40 kN lower everywhere."""
    rpm = np.linspace(40.0, 180.0, 8)
    wob = np.linspace(40.0, 200.0, 161)
    own = wob[:, None] - (60.0 + 0.1 * rpm[None, :])
    ref = wob[:, None] - (100.0 + 0.1 * rpm[None, :])
    entry = {"x": "top_drive.target_rpm", "y": "rock.wob_kn", "x_values": rpm.tolist(),
             "y_values": wob.tolist(), "growth": own.tolist(),
             "reference_growth": ref.tolist()}  # fmt: skip
    text = shift_sentence(entry)
    assert "WOB 64–78 kN for this string" in text
    assert "104–118 kN for the uniform reference string" in text
    assert "40 kN lower on average" in text


def test_no_reference_boundary_means_no_sentence() -> None:
    entry = {"x": "top_drive.target_rpm", "y": "rock.wob_kn", "x_values": [1.0, 2.0],
             "y_values": [1.0, 2.0], "growth": [[1.0, 1.0], [1.0, 1.0]]}  # fmt: skip
    assert shift_sentence(entry) == ""


def test_the_reference_string_drops_the_string_the_well_and_the_bit_body() -> None:
    """Sections, mud, path, friction and the bit's body go; the rock, the top drive and the
    map's own axes stay. The reference string itself has no reference."""
    real = {"string.sections": "[]", "string.element_length_m": 10, "well.friction_static": 0.3,
            "bit.mass_kg": 300, "rock.wob_kn": 120, "top_drive.kp": 500}  # fmt: skip
    assert reference_string_overrides(real) == {"rock.wob_kn": 120, "top_drive.kp": 500}
    assert reference_string_overrides({"rock.wob_kn": 120, "string.n_elements": 20}) is None
