"""Mutation testing of robcal's core, one module at a time, with mutmut 3 (not part of CI).

For each core module this builds a scratch workspace (a copy of ``src/`` and ``tests/`` plus a
``setup.cfg`` with a ``[mutmut]`` section), so the repository's own files are never touched and
mutmut's output (``mutants/``) never lands in the work tree. Each workspace mutates only that
module's files and collects and runs only the test files mapped to it below; within those, mutmut
runs for each mutant only the tests that call the mutated function.

Usage (from anywhere; ``pip install -e ".[dev]"`` brings mutmut)::

    python tools/mutation.py                       # every core module, 20 min each at most
    python tools/mutation.py metrics checks        # some modules
    python tools/mutation.py --budget 300 --root /tmp/pristine   # another checkout, 5 min each
    python tools/mutation.py --survivors metrics   # list the surviving mutants (with diffs)

A module's budget is wall-clock seconds for its mutmut run; mutmut tests the mutants with the
fastest tests first and the mutants not reached are reported as "not checked" and left out of
the score (so a budget-limited score is a sample). Scores are killed / (checked - equivalent),
where a mutant "killed" includes timeouts, and "equivalent" are the survivors that match one of
``EQUIVALENT_RULES`` or are named in ``EQUIVALENT`` below (each with its reason, mirrored in
docs/mutation.md; ``--equivalents`` lists them).

numba: functions compiled with ``@njit`` (all of ``_kernels.py`` and the filters' kernels) are
not mutated: mutmut skips decorated functions, and ``_kernels.py`` is excluded outright.
"""

from __future__ import annotations

import argparse
import difflib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

#: core module -> (files to mutate, relative to src/; test files that exercise it; pytest -k)
MODULES: dict[str, tuple[list[str], list[str], str]] = {
    "kinematics": (
        ["robcal/kinematics.py", "robcal/rotations.py"],
        [
            "test_kinematics.py",
            "test_kinematics_many.py",
            "test_rotations.py",
            "test_point_distance.py",
            "test_position.py",
            "test_urdf.py",
        ],
        "",
    ),
    "measurements": (
        ["robcal/measurements/*"],
        [
            "test_measurements_batched.py",
            "test_measurement_fits.py",
            "test_conformance.py",
            "test_point_distance.py",
            "test_position.py",
            "test_combined.py",
        ],
        "not hybrid",
    ),
    "problems": (
        ["robcal/problems/*", "robcal/parameters.py"],
        [
            "test_problem.py",
            "test_conformance.py",
            "test_joint_blocks.py",
            "test_parameters.py",
            "test_combined.py",
            "test_point_distance.py",
            "test_position.py",
            "test_measurements_batched.py",
        ],
        "not hybrid",
    ),
    "identifiability": (
        ["robcal/identifiability.py"],
        [
            "test_identifiability.py",
            "test_parallel_axes.py",
            "test_identifiability_ranks.py",
            "test_identifiability_reasons.py",
            "test_identifiability_edges.py",
        ],
        "",
    ),
    "estimators": (
        ["robcal/estimators/*"],
        [
            "test_estimators.py",
            "test_ekf.py",
            "test_rpf.py",
            "test_filters_on_problems.py",
            "test_estimator_references.py",
            "test_estimator_api.py",
        ],
        "not ekf+rpf and not hybrid",
    ),
    "checks": (
        ["robcal/checks.py"],
        ["test_checks.py", "test_red_team.py"],
        "checks or identical or mirrored or reversed or negative_readings",
    ),
    "io/dataset": (
        ["robcal/io/dataset.py"],
        [
            "test_dataset_inputs.py",
            "test_dataset.py",
            "test_dataset_units.py",
            "test_input_files.py",
            "test_simulate_poses_file.py",
            "test_red_team.py",
        ],
        "not poses_too_close",
    ),
    "metrics": (["robcal/metrics.py"], ["test_metrics.py", "test_calibration.py"], ""),
    "compensation": (
        ["robcal/compensation.py"],
        [
            "test_compensation.py",
            "test_compensation_limits.py",
            "test_compliance_compensation.py",
            "test_joint_blocks_independent.py",
            "test_red_team.py",
        ],
        "compensat",
    ),
    "sanity": (
        ["robcal/sanity.py"],
        ["test_sanity_limits.py", "test_sanity_frames.py", "test_pair_file.py", "test_red_team.py"],
        "sanity or pair_file or mirrored or reversed or identical",
    ),
    "splits": (
        ["robcal/splits.py"],
        ["test_splits.py", "test_splits_limits.py", "test_kfold_out_of_sample.py"],
        "",
    ),
    "compliance": (
        ["robcal/problems/compliance.py"],
        [
            "test_joint_blocks_independent.py",
            "test_compliance.py",
            "test_compliance_compensation.py",
        ],
        "",
    ),
    "io/pair_file": (
        ["robcal/io/pair_file.py"],
        ["test_pair_file.py", "test_pair_file_poses.py", "test_read_paths_units.py"],
        "not campaign",
    ),
    "io/pose_file": (
        ["robcal/io/pose_file.py"],
        ["test_pose_file.py", "test_pose_map_fields.py", "test_read_paths_units.py"],
        "not campaign",
    ),
    "io/tables": (
        ["robcal/io/tables.py"],
        ["test_tables.py", "test_red_team.py"],
        "tables or semicolon or decimal_commas or title_rows or date_column",
    ),
    "io/robot_file": (
        ["robcal/io/robot_file.py"],
        [
            "test_robot_file_keys.py",
            "test_robot_file_sections.py",
            "test_robot_file.py",
            "test_tolerances.py",
            "test_red_team.py",
            "test_input_files.py",
        ],
        "robot_file or robot_keys or radians or tolerance or (input_files and (number or "
        "range_checked or declared or reach or radian or beyond_a_turn or builtin))",
    ),
    "sizes": (["robcal/sizes.py"], ["test_sizes.py"], "not ctrl_c_during_a_long_plan"),
    "io/bag": (
        ["robcal/io/bag.py"],
        ["test_bag_kinds.py", "test_bag.py", "test_red_team.py"],
        "bag",
    ),
    "io/urdf_import": (
        ["robcal/io/urdf_import.py"],
        ["test_urdf_import_edges.py", "test_urdf_import.py", "test_red_team.py"],
        "urdf or mimic",
    ),
}

#: Lines not to mutate, per module (mutmut's ``do_not_mutate_patterns``), each with its reason.
NOT_MUTATED: dict[str, tuple[list[str], str]] = {
    "io/robot_file": (
        [r'folder = resources\.files\("robcal"\) / "robots"', r"p\.name\[:-5\] for p in folder"],
        "the body of builtin_names: conftest calls it at import (the `builtin` fixture's params), "
        "so a trampolined builtin_names fails mutmut's forced-fail run with a conftest error",
    ),
}

#: Mutants judged equivalent: (removed line, added line) patterns of a one-line change that cannot
#: alter behaviour, each with its reason. Every survivor that matches is listed, with the rule, by
#: ``--survivors`` and in docs/mutation.md; anything else that survives counts against the score.
EQUIVALENT_RULES: list[tuple[str, str, str]] = [
    (
        r"dtype=np\.float64",
        r"(dtype=None|,\s*\))",
        "float64 in, float64 out: every caller passes float64 arrays or lists of floats",
    ),
    (
        r"^(?!.*np\.(zeros|ones|empty|full|array)\().*dtype=np\.intp",
        r"(dtype=None|, \))",
        "numpy's default integer is int64, which is intp on the 64-bit platforms robcal supports",
    ),
    (
        r"^(?!.*np\.(zeros|ones|empty|full|array)\().*dtype=np\.int64",
        r"(dtype=None|, \))",
        "numpy's default integer is int64",
    ),
    (
        r"np\.array\(\[.*dtype=bool",
        r"(dtype=None|, \))",
        "a list of Python bools makes a bool array anyway",
    ),
    (
        r"\.reshape\(-1\)",
        r"\.reshape\((None|-2)\)",
        "the array is already one-dimensional there (or is reduced over every axis): reshape(None) "
        "keeps the shape and numpy reads any negative size as 'the rest'",
    ),
    (
        r"reshape\((.*)-1(.*)\)",
        r"reshape\((.*)-2(.*)\)",
        "numpy reads any negative size as 'the rest'",
    ),
    (r'float\("(nan|inf)"\)', r'float\("(NAN|INF)"\)', "float() parses nan and inf case-blind"),
    (r"compute_uv=False", r"compute_uv=None", "None is falsy: the same branch of numpy's svd"),
    (
        r"full_matrices=False",
        r"full_matrices=None",
        "None is falsy: the same branch of numpy's svd",
    ),
    (r"rcond=None", r"lstsq\([^)]*\)", "rcond=None is numpy's default since numpy 2.0"),
    (r'einsum\("[a-z,>-]+"', r'einsum\("[A-Z,>-]+"', "a consistent renaming of einsum indices"),
    (r'encoding="utf-8"', r'encoding="UTF-8"', "codec names are case-blind"),
    (
        r"regex=False",
        r"(regex=None|regex=True|, \))",
        "replacing ',' by '.': ',' has no regex meaning, and regex=False is pandas' default",
    ),
]

_KERNEL_ARGS = "the compiled kernel reads only t0[0:3] and tests Jr.shape[0] > 0 before Jr or Rf"
_MANY_Q = (
    "the reshape below is evaluated on the original q, so a (n_poses, n) or (n_robots, "
    "n_poses, n) array gives the same (n_sets, n_poses, n) either way"
)
_SMALL = (
    "below 1e-8 rad the E @ E term is under 1e-16: any coefficient of order one gives the "
    "same matrix to round-off; and `safe` only feeds the branch np.where discards"
)
_SCALE_ONLY = (
    "column scaling is for conditioning only: lstsq of (J0 / s) y = -r0 with x = y / s "
    "has the same solution for any positive s, including s = 1"
)
_LAST_FRAME = (
    "the last frame's origin: any point of the last axis gives the same tool point (the tool "
    "offset is measured from it)"
)
_LAST_X = "the last frame's x: any unit vector perpendicular to its axis (the tool absorbs it)"
_PARALLEL = (
    "parallel axes: any common normal is one (foot1 stays on line 1); d of the two joints "
    "absorbs where"
)
_HELPER = (
    "the helper vector of 'any perpendicular' is scaled, or at |z[0]| = 0.9 exactly, or in the "
    "branch |z[0]| >= 0.9 where it cannot be parallel to z: the cross product stays a valid "
    "perpendicular, normalized after"
)
#: Explicit judgements, name -> reason (names as mutmut 3.8 numbers the current sources; re-judge
#: them when a function changes).
EQUIVALENT: dict[str, str] = {
    "robcal.kinematics.x__args__mutmut_4": _KERNEL_ARGS,
    "robcal.kinematics.x_tool_point_jacobian__mutmut_15": _KERNEL_ARGS,
    "robcal.kinematics.x_tool_point_jacobian__mutmut_37": _KERNEL_ARGS,
    "robcal.kinematics.x_tool_point_jacobian__mutmut_38": _KERNEL_ARGS,
    "robcal.kinematics.x_tool_point_jacobian__mutmut_39": _KERNEL_ARGS,
    "robcal.kinematics.xǁManyRobotsǁ__init____mutmut_35": "base has 6 columns: 3:7 is 3:6",
    "robcal.kinematics.xǁManyRobotsǁ__init____mutmut_38": _KERNEL_ARGS,
    **{
        f"robcal.kinematics.xǁManyRobotsǁtool_points__mutmut_{k}": _MANY_Q
        for k in (14, 15, 16, 17, 25)
    },
    **{
        f"robcal.rotations.x_left_jacobian_inverse__mutmut_{k}": _SMALL
        for k in (16, 19, 25, 27, 33, 34, 35, 49, 55)
    },
    "robcal.rotations.x_rpy_axes__mutmut_2": "column 0 of Rx(rx) is e_x whatever rx (even nan)",
    "robcal.rotations.x_rpy_axes__mutmut_8": "column 0 of Rx(rx) is e_x whatever rx",
    "robcal.rotations.x_rpy_axes__mutmut_17": "column 1 of Ry(ry) is e_y whatever ry",
    "robcal.rotations.x_rpy_derivatives__mutmut_23": (
        "Ry[2, 0] only meets row 0 of dRx and column 2 of dRz, both zero"
    ),
    "robcal.identifiability.x_scaled__mutmut_34": (
        "the guarded denominator only matters for zero columns, which np.where sets to 0"
    ),
    "robcal.identifiability.x_scaled__mutmut_40": (
        "the guarded denominator only matters for zero columns, which np.where sets to 0"
    ),
    "robcal.identifiability.x__pivoted_subset__mutmut_6": "full and economic QR pivot alike",
    "robcal.identifiability.x__dependent_members__mutmut_5": (
        "rows of Vt beyond len(s) are never read"
    ),
    "robcal.identifiability.x__dependent_members__mutmut_6": (
        "rows of Vt beyond len(s) are never read"
    ),
    "robcal.identifiability.x__explain_pair__mutmut_12": "d parameters always have a joint",
    "robcal.identifiability.x__explain_pair__mutmut_14": "d parameters always have a joint",
    "robcal.identifiability.x_analyze__mutmut_17": "jacobian(None) is jacobian(zeros)",
    "robcal.identifiability.x_analyze__mutmut_147": (
        "the chosen columns are independent by construction: their smallest singular value is "
        "never 0"
    ),
    **{
        f"robcal.estimators.lm.x_linearized_step__mutmut_{k}": _SCALE_ONLY
        for k in (7, 9, 12, 18, 19, 20)
    },
    "robcal.estimators.lm.x_linearized_step__mutmut_3": "residuals_and_jacobian(None) is at zeros",
    **{
        f"robcal.problems.compliance.xǁComplianceǁtorques__mutmut_{k}": (
            "_column never reads its n argument (the shape says it all)"
        )
        for k in (20, 30)
    },
    **{
        f"robcal.io.pair_file.x__by_pose_number__mutmut_{k}": (
            "number_col is only tested against None; its text is never read"
        )
        for k in (16, 17)
    },
    "robcal.io.pair_file.x__by_pose_number__mutmut_46": "astype(None) is astype(float64)",
    "robcal.io.pair_file.x_read_pair_file__mutmut_10": (
        "the table reader never reads the map's decimal (the columns are parsed with cols.decimal)"
    ),
    "robcal.splits.x_split__mutmut_82": "replace=None is falsy: the same draw as replace=False",
    "robcal.sanity.x_check_joint_units__mutmut_36": (
        "no float reads exactly 60 deg through np.degrees (59.99999999999999 is followed by "
        "60.00000000000001; tested), so > 60 and >= 60 agree on every input"
    ),
    "robcal.sanity.x_check_reading_scale__mutmut_6": "None stored in a bool array is False",
    "robcal.sanity.x_check_reading_scale__mutmut_9": (
        "select() of every pose is the same data; the shortcut only saves a copy"
    ),
    **{
        f"robcal.sanity.x_check_reading_scale__mutmut_{k}": (
            "the ratio is read only when tool > 50 mm, where it is seen / tool either way"
        )
        for k in (52, 53)
    },
    **{
        f"robcal.sanity.x_check_reading_scale__mutmut_{k}": (
            "the message's advice is chosen only for a refused ratio, <= 0.02 or >= 50: "
            "ratio > 1, >= 1 and > 2 pick the same"
        )
        for k in (65, 66)
    },
    **{
        f"robcal.io.robot_file.x__tolerances_doc__mutmut_{k}": (
            "only the 'angle' kind is read (to write degrees): an entry whose kind is anything "
            "else, or none, is written in mm either way"
        )
        for k in (5, 6, 7, 8)
    },
    **{
        f"robcal.io.robot_file.x_known_keys__mutmut_{k}": (
            "only close[0] is read: the best match comes first whatever n, and 0.6 is "
            "difflib's default cutoff"
        )
        for k in (17, 18, 20)
    },
    **{
        f"robcal.io.robot_file.x_known_keys__mutmut_{k}": (
            "every known key it is given (ROBOT_KEYS, SECTION_KEYS) is lower case, so the lowered "
            "key's exact match has ratio 1 and get_close_matches names it first: `same` only "
            "saves the search"
        )
        for k in (5, 6, 8)
    },
    **{
        f"robcal.compensation.x__correct_nominal_solutions__mutmut_{k}": (
            "comp is solved for exactly `rows`, so comp.reasons has one entry per row: strict "
            "never fires"
        )
        for k in (73, 76, 77)
    },
    **{
        f"robcal.compensation.x_check_same_robot__mutmut_{k}": (
            "Robot.parameters() lists the same names for every robot of n joints (39 for six, "
            "beta included), and _check_pair has checked the joint counts: strict never fires"
        )
        for k in (24, 27, 28)
    },
    "robcal.compensation.x__min_singular_value__mutmut_1": (
        "the empty guard only saves work: the Jacobian and SVD of no rows give shape (0,) too"
    ),
    **{
        f"robcal.compensation.x__min_singular_value__mutmut_{k}": (
            "`zeros` only feeds _scaled's stacked residuals, which are discarded (only Js is read)"
        )
        for k in (17, 18)
    },
    "robcal.compensation.x__solve__mutmut_99": (
        "J^T (J J^T + lambda I)^-1 = (J^T J + lambda I)^-1 J^T for any J (the push-through "
        "identity): at m == n_joints either branch takes the same step; the test only picks the "
        "smaller system"
    ),
    "robcal.compensation.x__correct_nominal_solutions__mutmut_94": (
        "match='pose' is Compensation's default"
    ),
    "robcal.io.dataset.x_read_poses__mutmut_68": (
        "a column name is never None: leaving None in `used` leaves the ignored list the same"
    ),
    "robcal.io.dataset.x_read_targets__mutmut_46": (
        "`joints` is only tested for truth: None and () alike"
    ),
    "robcal.io.dataset.x__find_joints__mutmut_47": (
        "max(found) is a joint that has a column and missing[0] one that has none: never equal"
    ),
    **{
        f"robcal.io.dataset.{name}": (
            "column_map_from_doc, the only caller, always passes the prefix: the default is "
            "never used"
        )
        for name in ("x__header_row__mutmut_1", "x__sigma__mutmut_1")
    },
    **{
        f"robcal.io.dataset.x_column_map_from_doc__mutmut_{k}": (
            "an absent section is None either way, and `or {}` makes it {}"
        )
        for k in (15, 17, 23, 25)
    },
    **{
        f"robcal.io.dataset.x__stations__mutmut_{k}": (
            "a table has at least one row here (an empty one is refused before), so the list is "
            "never empty and its ints make an int64 (= intp) array anyway"
        )
        for k in (29, 31)
    },
    **{
        f"robcal.io.bag.x_write_bag_csv__mutmut_{k}": (
            "every cell written is ASCII (numbers and the fixed names j1.., COLUMNS, time_s, "
            "joint_gap_ms): any locale codec writes the same bytes"
        )
        for k in (22, 25)
    },
    "robcal.io.bag.x_pair__mutmut_34": "side='left' is searchsorted's default",
    "robcal.io.bag.x_pair__mutmut_38": (
        "idx == tj.size only for a measurement after the last joint state, which is never equal "
        "to tj[-1]: `exact` is the same"
    ),
    "robcal.io.bag.x_pair__mutmut_61": (
        "i1 = 0 only for a measurement at or before the first joint state: before is dropped, "
        "at it is exact (its q and gap 0 are taken from the exact branch)"
    ),
    "robcal.io.bag.x_pair__mutmut_73": (
        "an exact stamp is an end of its bracket (searchsorted left), so the minimum of the "
        "distances to the bracket's ends is 0 there anyway"
    ),
    "robcal.io.bag.x_pair__mutmut_129": (
        "the floor only matters for a bracket of 0 or 1 ns, where a measurement can only be at "
        "an end (integer ns): exact, or w * 0"
    ),
    **{
        f"robcal.io.bag.x_pair__mutmut_{k}": "astype(None) is astype(float64)"
        for k in (121, 123, 157)
    },
    "robcal.io.robot_file.x__compliance__mutmut_37": (
        "_array returns float64 already (the float rule's mutant, its diff taking a blank line)"
    ),
    "robcal.io.robot_file.x_robot_to_yaml__mutmut_159": "sort_keys=None is falsy, as False",
    "robcal.io.robot_file.x_load_robot__mutmut_13": (
        "the built-in files all parse (test_builtins_load_and_name_sources), so `where`, which "
        "only errors show, is never read"
    ),
    "robcal.io.robot_file.x_load_robot__mutmut_16": (
        "the built-in files are ASCII: any locale codec (all extend ASCII) reads them alike"
    ),
    "robcal.io.robot_file.x__gravity__mutmut_9": (
        "the list's length is checked to be 3 just before: the count _array checks is never off"
    ),
    "robcal.io.robot_file.x__point_mass__mutmut_52": (
        "the list's length is checked to be 3 just before: the count _array checks is never off"
    ),
    **{
        f"robcal.io.robot_file.x__frames__mutmut_{k}": (
            "doc.get(frame) of an absent frame is None either way, and `or {}` makes it {}"
        )
        for k in (20, 22)
    },
    **{
        f"robcal.io.robot_file.x__masses__mutmut_{k}": (
            "an absent source is None either way, and `or ''` makes it ''"
        )
        for k in (22, 24)
    },
    **{
        f"robcal.io.robot_file.x_robot_to_yaml__mutmut_{k}": (
            "Robot holds base (6,) and tool (3,) (checked when built): both sides of each zip "
            "are 3 long, so strict never fires"
        )
        for k in (64, 67, 76, 80, 83, 92, 98, 101, 109)
    },
    "robcal.checks.x_steps__mutmut_3": (
        "callers pass the nominal tool points of the same dataset: recomputing them gives the "
        "same points"
    ),
    **{
        f"robcal.checks.x_close_poses__mutmut_{k}": (
            "the guard only saves work: with min_move_mm <= 0 no step is below it (steps are "
            "never negative), and one pose has no step; either way the result is an empty intp "
            "array"
        )
        for k in (1, 2)
    },
    **{
        f"robcal.io.tables.x__csv_rows__mutmut_{k}": (
            "csv.reader of a one-line list always yields one row ([] for a blank line): next's "
            "default is never used"
        )
        for k in (2, 4)
    },
    "robcal.io.tables.x__read_csv__mutmut_1": "read_table always passes header_row",
    "robcal.io.tables.x__read_csv__mutmut_6": "codec names are case-blind",
    **{
        f"robcal.io.tables.x_decimal_mark__mutmut_{k}": (
            "the counts are only tested for being non-zero"
        )
        for k in (13, 17)
    },
    **{
        f"robcal.sanity.{name}": "mirror=None is falsy: the proper rotation, as mirror=False"
        for name in (
            "x_check_handedness__mutmut_15",
            "x_check_joint_order__mutmut_28",
            "x_check_joint_order__mutmut_40",
        )
    },
    **{
        f"robcal.sanity.x__rigid_misfit__mutmut_{k}": (
            "the other factor is centred (its rows sum to 0), so adding a centroid to every row "
            "of one factor adds nothing to the cross-covariance"
        )
        for k in (8, 9)
    },
    "robcal.sanity.x__distance_misfit__mutmut_28": (
        "no station with enough poses: written and reversed are fitted on the same stations, so "
        "both are 0.0 (or 1.0), below BAD_FIT_MM either way: no verdict"
    ),
    **{f"robcal.io.urdf_import.x__axis_frames__mutmut_{k}": _LAST_FRAME for k in (26, 27, 28, 34)},
    **{f"robcal.io.urdf_import.x__axis_frames__mutmut_{k}": _LAST_X for k in (37, 40, 43, 45)},
    "robcal.io.urdf_import.x__axis_frames__mutmut_5": (
        "the first frame's origin: any point of axis 0 (its foot from points[1] is one); the "
        "base absorbs it"
    ),
    **{f"robcal.io.urdf_import.x__common_normal__mutmut_{k}": _PARALLEL for k in (9, 15)},
    **{
        f"robcal.io.urdf_import.x__common_normal__mutmut_{k}": _HELPER for k in (84, 89, 91, 92, 93)
    },
    **{f"robcal.io.urdf_import.x__last_x__mutmut_{k}": _HELPER for k in (8, 13, 15, 16, 17)},
    "robcal.io.urdf_import.x__last_x__mutmut_20": (
        "x_prev is the common normal of the previous axis and this one, so perpendicular to z: "
        "dot(x_prev, z) is 0 and the sign of the projection does not matter"
    ),
    **{
        f"robcal.io.urdf_import.x__last_x__mutmut_{k}": (
            "x_prev is a unit vector perpendicular to z, so proj has norm 1; taken or not, the "
            "last x is perpendicular to z, which is all the tool offset needs"
        )
        for k in (27, 28)
    },
    "robcal.sizes.x_require__mutmut_7": (
        "count 0 needs 0 bytes, which always fit (the budget is never negative)"
    ),
    "robcal.estimators.base.x_least_squares_covariance__mutmut_11": (
        "m > n here: full and reduced SVD give the same s and Vt"
    ),
    "robcal.estimators.base.x_least_squares_covariance__mutmut_12": (
        "m > n here: full and reduced SVD give the same s and Vt"
    ),
}

STATUS = {
    1: "killed",
    3: "killed",
    36: "killed",  # timeout
    -24: "killed",
    24: "killed",
    152: "killed",
    255: "killed",
    0: "survived",
    2: "not checked",  # interrupted when the budget ran out
    5: "no tests",
    33: "no tests",
    34: "skipped",
    37: "killed",  # caught by type check (not configured)
    -11: "segfault",
    -9: "segfault",
}


def workspace(root: Path, module: str, scratch: Path) -> Path:
    """A fresh copy of ``root``'s src/ and tests/ with a [mutmut] section for ``module``."""
    globs, tests, keyword = MODULES[module]
    work = scratch / module.replace("/", "_")
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.nbi", "*.nbc")
    shutil.copytree(root / "src", work / "src", ignore=ignore)
    shutil.copytree(root / "tests", work / "tests", ignore=ignore)
    test_paths = [f"tests/{t}" for t in tests if (root / "tests" / t).exists()]
    args = ["-x", "-q", "-p", "no:cacheprovider", "-p", "no:randomly"]
    if keyword:
        args += ["-k", keyword]
    cfg = [
        "[mutmut]",
        "source_paths = src",
        "only_mutate =",
        *[f"    src/{g}" for g in globs],
        "do_not_mutate =",
        "    src/robcal/_kernels.py",
        *(
            ["do_not_mutate_patterns =", *[f"    {p}" for p in NOT_MUTATED[module][0]]]
            if module in NOT_MUTATED
            else []
        ),
        "pytest_add_cli_args =",
        *[f"    {a}" for a in args],
        "pytest_add_cli_args_test_selection =",
        *[f"    {t}" for t in test_paths],
        "also_copy =",
        "    tests",
        "    setup.cfg",
        "",
        "[tool:pytest]",
        "testpaths = tests",
        "",
    ]
    (work / "setup.cfg").write_text("\n".join(cfg))
    return work


def run_module(
    work: Path, budget: float, children: int, only: list[str] | None = None
) -> tuple[float, bool]:
    """Run mutmut in ``work`` for at most ``budget`` seconds; (seconds taken, finished).

    ``only``: mutant name patterns (fnmatch, e.g. ``robcal.sanity.x_check_joint_order*``); the
    other mutants are left "not checked", so the score is that of the functions matched."""
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    log = (work / "mutmut.log").open("w")
    start = time.monotonic()
    cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", str(children), *(only or [])]
    proc = subprocess.Popen(cmd, cwd=work, stdout=log, stderr=subprocess.STDOUT, env=env)
    try:
        proc.wait(timeout=budget)
        finished = True
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)  # mutmut saves what it has and stops its workers
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        finished = False
    return time.monotonic() - start, finished


def results(work: Path) -> dict[str, str]:
    """Mutant name -> status from mutmut's .meta files in ``work/mutants``."""
    out: dict[str, str] = {}
    for meta in (work / "mutants").rglob("*.py.meta"):
        data = json.loads(meta.read_text())
        for name, code in data.get("exit_code_by_key", {}).items():
            out[name] = "not checked" if code is None else STATUS.get(code, "suspicious")
    return out


def mutant_diffs(work: Path) -> dict[str, tuple[list[str], list[str]]]:
    """Mutant name -> (removed lines, added lines) against the original function, from the
    mutated sources mutmut wrote (no mutmut call per mutant)."""
    out: dict[str, tuple[list[str], list[str]]] = {}
    for path in (work / "mutants" / "src").rglob("*.py"):
        text = path.read_text()
        if "__mutmut_orig" not in text:
            continue
        module = ".".join(path.relative_to(work / "mutants" / "src").with_suffix("").parts)
        module = module.removesuffix(".__init__")
        funcs: dict[str, list[str]] = {}
        current: list[str] | None = None
        for line in text.splitlines():  # a scan, not ast: the mutated files are large
            match = re.match(r"\s*def (\S+__mutmut_\w+)\(", line)
            if match:
                current = funcs.setdefault(match.group(1), [])
            elif current is not None and line.strip() and not line.startswith((" ", "\t", ")")):
                current = None
            if current is not None:
                current.append(line)
        for name, body in funcs.items():
            base, _, tag = name.rpartition("__mutmut_")
            if tag == "orig" or base + "__mutmut_orig" not in funcs:
                continue
            orig = funcs[base + "__mutmut_orig"]
            diff = list(difflib.unified_diff(orig[1:], body[1:], lineterm="", n=0))
            removed = [d[1:].strip() for d in diff if d.startswith("-") and not d.startswith("---")]
            added = [d[1:].strip() for d in diff if d.startswith("+") and not d.startswith("+++")]
            out[f"{module}.{name}"] = (removed, added)
    return out


def judged_equivalent(name: str, diff: tuple[list[str], list[str]] | None) -> str | None:
    """The reason a survivor is equivalent, or None."""
    if name in EQUIVALENT:
        return EQUIVALENT[name]
    if diff is None or len(diff[0]) != 1 or len(diff[1]) != 1:
        return None
    old, new = diff[0][0], diff[1][0]
    if re.sub(r'float\("(NAN|INF)"\)', lambda m: f'float("{m.group(1).lower()}")', new) == old:
        return "float() parses nan and inf case-blind"
    for before, after, reason in EQUIVALENT_RULES:
        if re.search(before, old) and re.search(after, new) and not re.search(before, new):
            return reason
    return None


def score(
    status: dict[str, str], diffs: dict[str, tuple[list[str], list[str]]] | None = None
) -> dict[str, float | int]:
    diffs = diffs or {}
    equivalent = [
        n for n, s in status.items() if s == "survived" and judged_equivalent(n, diffs.get(n))
    ]
    checked = [n for n, s in status.items() if s not in ("not checked", "skipped")]
    killed = sum(1 for n in checked if status[n] == "killed")
    denominator = len(checked) - len(equivalent)
    return {
        "total": len(status),
        "checked": len(checked),
        "killed": killed,
        "survived": sum(1 for n in checked if status[n] == "survived") - len(equivalent),
        "no_tests": sum(1 for n in checked if status[n] == "no tests"),
        "equivalent": len(equivalent),
        "score": 100.0 * killed / denominator if denominator else float("nan"),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", default=list(MODULES), help=", ".join(MODULES))
    parser.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[1])
    parser.add_argument("--scratch", type=Path, default=Path("/tmp/robcal-mutation"))
    parser.add_argument("--budget", type=float, default=1200.0, help="seconds per module")
    parser.add_argument("--children", type=int, default=1, help="mutmut workers (2 cores!)")
    parser.add_argument("--survivors", action="store_true", help="only list survivors")
    parser.add_argument("--report", action="store_true", help="scores of the last run, no run")
    parser.add_argument(
        "--equivalents", action="store_true", help="markdown list of the judged-equivalent ones"
    )
    parser.add_argument("--json", type=Path, help="also write the scores here")
    parser.add_argument(
        "--only",
        action="append",
        help="mutant name pattern to run (repeatable; e.g. 'robcal.sanity.x_check_joint_order*')",
    )
    opts = parser.parse_args()
    unknown = set(opts.modules) - set(MODULES)
    if unknown:
        parser.error(f"unknown modules {sorted(unknown)}; choose from {list(MODULES)}")
    scratch = opts.scratch / opts.root.resolve().name
    summary = {}
    for module in opts.modules:
        work = scratch / module.replace("/", "_")
        seconds, finished = 0.0, True
        if not (opts.survivors or opts.report or opts.equivalents):
            work = workspace(opts.root.resolve(), module, scratch)
            seconds, finished = run_module(work, opts.budget, opts.children, opts.only)
        elif not work.exists():
            continue
        status = results(work)
        diffs = mutant_diffs(work)
        if opts.equivalents:
            by_reason: dict[str, list[str]] = {}
            for name in sorted(n for n, s in status.items() if s == "survived"):
                why = judged_equivalent(name, diffs.get(name))
                if why:
                    by_reason.setdefault(why, []).append(name.split(".x")[-1].lstrip("_ǁ"))
            print(f"\n**{module}**\n")
            for why, names in sorted(by_reason.items(), key=lambda kv: -len(kv[1])):
                print(f"- {why} ({len(names)}): {', '.join(f'`{n}`' for n in names)}")
            continue
        if opts.survivors:
            for name in sorted(n for n, s in status.items() if s in ("survived", "no tests")):
                why = judged_equivalent(name, diffs.get(name))
                tag = f" (equivalent: {why})" if why else ""
                print(f"--- {name}: {status[name]}{tag}")
                removed, added = diffs.get(name, ([], []))
                print("\n".join([*(f"-    {r}" for r in removed), *(f"+    {a}" for a in added)]))
            continue
        s = score(status, diffs)
        s.update(seconds=round(seconds), finished=finished)
        summary[module] = s
        print(
            f"{module:16s} score {s['score']:5.1f}%  killed {s['killed']}/{s['checked']} checked "
            f"of {s['total']} (survived {s['survived']}, no tests {s['no_tests']}, "
            f"equivalent {s['equivalent']}) in {s['seconds']} s"
            + ("" if finished else " [budget reached]"),
            flush=True,
        )
    if opts.json and summary:
        opts.json.write_text(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
