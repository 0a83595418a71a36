"""Pose column maps (robcal.io.pose_file.pose_columns_from_doc): every field read into its
place, every default, and every refusal word for word."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from robcal.errors import DataError, InputError
from robcal.io.pose_file import PoseColumns, pose_columns_from_doc, read_pose_file

#: io/pose_file.py reads the joints and orientation names inside the try that prefixes
#: PoseColumns' own errors with the file, so their message names the file twice
#: ("map.yaml: map.yaml: field ..."); drop the markers with the fix.
DOUBLED = "the file named twice: names() called inside the try of pose_columns_from_doc"
BASE: dict[str, Any] = {"orientation": "quat-wxyz", "sigma": {"position": 0.02,
                                                              "orientation": 0.005}}  # fmt: skip


def test_every_field_lands_in_its_place() -> None:
    doc = {
        **BASE,
        "columns": {"joints": ["q1", "q2", "q3", "q4", "q5", "q6"], "position": ["px", "py", "pz"],
                    "orientation": ["w", "x", "y", "z"]},
        "units": {"joints": "rad", "length": "m"},
        "decimal": ",",
        "sheet": "poses",
    }  # fmt: skip
    cols = pose_columns_from_doc(doc, "map.yaml")
    joints = ("q1", "q2", "q3", "q4", "q5", "q6")
    assert cols == PoseColumns("quat-wxyz", 0.02, 0.005, joints=joints,
                               position=("px", "py", "pz"), orientation=("w", "x", "y", "z"),
                               joint_unit="rad", length_unit="m", decimal=",",
                               sheet="poses")  # fmt: skip


def test_the_defaults() -> None:
    for doc in (BASE, {**BASE, "columns": None, "units": None}, {**BASE, "units": {}}):
        cols = pose_columns_from_doc(doc, "map.yaml")
        assert cols == PoseColumns("quat-wxyz", 0.02, 0.005)
        assert (cols.joints, cols.position, cols.orientation) == (None, ("x_mm", "y_mm", "z_mm"),
                                                                  None)  # fmt: skip
        assert (cols.joint_unit, cols.length_unit, cols.decimal, cols.sheet) == ("deg", "mm", ".",
                                                                                 None)  # fmt: skip


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ([1, 2], "map.yaml: expected a mapping with 'columns', 'orientation' and 'sigma'"),
        ({**BASE, "units": ["m"]},
         "map.yaml: field 'p.units' must be a mapping of joints, length"),
        ({**BASE, "sigma": 0.02},
         "map.yaml: field 'p.sigma' must be a mapping of position, orientation"),
        ({"sigma": BASE["sigma"]},
         "map.yaml: field 'p.orientation' is missing: name the convention, e.g. 'orientation: "
         "quat-wxyz'"),
        ({**BASE, "sigma": {"position": "0.02", "orientation": 0.005}},
         "map.yaml: field 'p.sigma.position' must be a number of mm (1 sigma), got '0.02'"),
        ({**BASE, "sigma": {"position": 0.02, "orientation": True}},
         "map.yaml: field 'p.sigma.orientation' must be a number of deg (1 sigma), got True"),
        ({**BASE, "columns": {"position": ["x", "y"]}},
         "map.yaml: field 'p.columns.position' must list 3 column names"),
        ({**BASE, "columns": {"joints": "j1"}},
         "map.yaml: field 'p.columns.joints' must list column names"),
        ({**BASE, "columns": {"orientation": "w"}},
         "map.yaml: field 'p.columns.orientation' must list column names"),
        ({**BASE, "units": {"joints": "grad"}},
         "map.yaml: joint unit 'grad' is unknown; expected deg or rad"),
    ],
)  # fmt: skip
def test_refusals_word_for_word(doc: Any, message: str) -> None:
    with pytest.raises(DataError) as err:
        pose_columns_from_doc(doc, "map.yaml", "p.")
    assert str(err.value) == message


def test_an_unknown_key_in_a_section_is_named_with_its_prefix() -> None:
    with pytest.raises(DataError, match=r"map\.yaml: field 'p\.units\.lenght' is unknown; did you "
                                        r"mean 'p\.units\.length'"):  # fmt: skip
        pose_columns_from_doc({**BASE, "units": {"lenght": "m"}}, "map.yaml", "p.")


def test_a_read_pose_file_states_the_columns_it_used(tmp_path: Path) -> None:
    """The returned columns are the resolved ones (joints found, units, decimal, sheet), and
    every bad cell names its file, row, column and unit."""
    t = pd.DataFrame({**{f"q{k}": [1.0 * k, 2.0 * k] for k in range(1, 7)},
                      "px": [1.0, 2.0], "py": [3.0, 4.0], "pz": [5.0, 6.0],
                      "qw": [1.0, 1.0], "qx": [0.0, 0.0], "qy": [0.0, 0.0],
                      "qz": [0.0, 0.0]})  # fmt: skip
    with pd.ExcelWriter(tmp_path / "p.xlsx") as xl:
        pd.DataFrame({"note": ["other"]}).to_excel(xl, sheet_name="notes", index=False)
        t.to_excel(xl, sheet_name="poses", index=False)
    joints = tuple(f"q{k}" for k in range(1, 7))
    cols = PoseColumns("quat-wxyz", 0.02, 0.005, joints=joints, position=("px", "py", "pz"),
                       joint_unit="rad", length_unit="m", sheet="poses")  # fmt: skip
    data = read_pose_file(tmp_path / "p.xlsx", 6, cols)
    assert data.path == str(tmp_path / "p.xlsx")
    assert data.columns == PoseColumns("quat-wxyz", 0.02, 0.005, joints=joints,
                                       position=("px", "py", "pz"),
                                       orientation=("qw", "qx", "qy", "qz"), joint_unit="rad",
                                       length_unit="m", sheet="poses")  # fmt: skip
    assert data.q[1, 2] == 6.0 and data.positions[1, 0] == 2000.0
    bad = t.astype(object)
    for col, unit in (("q2", "rad"), ("py", "m"), ("qx", "1")):
        b = bad.copy()
        b.loc[1, col] = "oops"
        b.to_csv(tmp_path / "b.csv", index=False)
        with pytest.raises(DataError) as err:
            read_pose_file(tmp_path / "b.csv", 6, replace(cols, sheet=None))
        assert str(err.value).startswith(f"{tmp_path / 'b.csv'} row 3, column '{col}': 'oops' "
                                         "is not a number; expected a number in")  # fmt: skip
        if col != "qx":
            assert str(err.value).endswith(f"in {unit}")
    with pytest.raises(DataError) as err:
        read_pose_file(tmp_path / "b.csv", 6, replace(cols, sheet=None, position=("a", "b", "c")))
    assert str(err.value).startswith(f"{tmp_path / 'b.csv'}: missing column(s) a, b, c")
    for what, unit in (("position", "mm"), ("orientation", "deg")):
        kw = {"sigma_mm": -1.0} if what == "position" else {"sigma_deg": 0.0}
        with pytest.raises(InputError) as ierr:
            replace(cols, **kw)
        assert str(ierr.value).startswith(f"the {what} sigma must be a positive number of {unit}")
