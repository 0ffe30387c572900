"""Reports in oilfield units (``report.units: oilfield``): labels and values alike."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from pipeline.errors import StudySpecError
from pipeline.report.data.results import in_display_units, reference_point
from pipeline.report.words import labels
from pipeline.study import load_study


@pytest.fixture
def oilfield():
    labels.set_unit_system("oilfield")
    yield
    labels.set_unit_system("si")


def test_oilfield_labels_and_factors(oilfield) -> None:
    """Exact conversions: 1 klbf = 4.4482216152605 kN, 1 kft·lbf = 1.3558179483314 kN·m,
    1 ft = 0.3048 m, 1 in = 25.4 mm, 1 ppg = 119.826 kg/m³; RPM stays."""
    assert labels.axis_label("rock.wob_kn") == "Target WOB [klbf]"
    assert labels.display_factor("rock.wob_kn") * 4.4482216152605 == pytest.approx(1.0)
    assert labels.unit_of("torque_top_max_knm") == "kft·lbf"
    assert labels.display_factor("tob_max_knm") * 1.3558179483314 == pytest.approx(1.0)
    assert labels.unit_of("rop_mean_m_h") == "ft/h"
    assert labels.display_factor("rop_mean_m_h") == pytest.approx(1 / 0.3048)
    assert labels.display_factor("bit_lift_max_mm") == pytest.approx(1 / 25.4)
    assert 1.0 / labels.display_factor("well.mud_density_kg_m3") == pytest.approx(119.826, rel=1e-5)
    assert labels.unit_of("top_drive.target_rpm") == "RPM"
    assert labels.display_factor("top_drive.target_rpm") == 1.0


def test_values_are_scaled_once_and_the_reference_with_them(oilfield) -> None:
    frame = pd.DataFrame({"rock.wob_kn": [44.482216152605], "regime": ["smooth"],
                          "top_drive.target_rpm": [100.0], "settled": [True]})  # fmt: skip
    shown = in_display_units(frame)
    assert shown["rock.wob_kn"].iloc[0] == pytest.approx(10.0)
    assert shown["top_drive.target_rpm"].iloc[0] == 100.0
    assert frame["rock.wob_kn"].iloc[0] == pytest.approx(44.482216152605)  # a copy
    assert reference_point()["rock.wob_kn"] == pytest.approx(120.0 / 4.4482216152605)


def test_si_is_the_default_and_changes_nothing() -> None:
    frame = pd.DataFrame({"rock.wob_kn": [120.0]})
    assert in_display_units(frame) is frame
    assert labels.axis_label("rock.wob_kn") == "Target WOB [kN]"


def test_an_unknown_unit_system_names_the_key(tmp_path: Path) -> None:
    study = tmp_path / "u.yaml"
    study.write_text("name: u\ngrid: {rock.wob_kn: [100, 120]}\nreport: {units: imperial}\n")
    with pytest.raises(StudySpecError, match=r"report\.units.*si, oilfield.*imperial"):
        load_study(study)
    study.write_text("name: u\ngrid: {rock.wob_kn: [100, 120]}\nreport: {units: oilfield}\n")
    assert load_study(study).report_units == "oilfield"
