"""Pose column maps (robcal.io.pose_file.pose_columns_from_doc): every field read into its
place, every default, and every refusal word for word."""

from __future__ import annotations

from typing import Any

import pytest

from robcal.errors import DataError
from robcal.io.pose_file import PoseColumns, pose_columns_from_doc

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
        pytest.param({**BASE, "columns": {"joints": "j1"}},
                     "map.yaml: field 'p.columns.joints' must list column names",
                     marks=pytest.mark.xfail(strict=True, reason=DOUBLED)),
        pytest.param({**BASE, "columns": {"orientation": "w"}},
                     "map.yaml: field 'p.columns.orientation' must list column names",
                     marks=pytest.mark.xfail(strict=True, reason=DOUBLED)),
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
