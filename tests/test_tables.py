"""robcal.io.tables: the cells of a CSV, XLSX or Parquet table, its header checked, its rows
numbered as a spreadsheet shows them, its decimal mark told from the cells."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from robcal.errors import DataError
from robcal.io.tables import (
    HEADER_SEARCH,
    check_header,
    decimal_mark,
    read_table,
    row_numbers,
    suggest,
)


def _joints(cells: list[str]) -> bool:
    return "j1" in cells


@pytest.mark.parametrize(
    ("index", "letter"),
    [(1, "B"), (25, "Z"), (26, "AA"), (27, "AB"), (51, "AZ"), (52, "BA"), (701, "ZZ"),
     (702, "AAA")],
)  # fmt: skip
def test_a_repeated_column_is_named_by_its_spreadsheet_letters(index: int, letter: str) -> None:
    header = [f"c{i}" for i in range(index + 1)]
    header[index] = "c0"
    with pytest.raises(DataError) as err:
        check_header(header, "f.csv")
    assert str(err.value) == (
        f"f.csv: column 'c0' appears 2 times in the header (row 1, columns A, {letter}); rename "
        "or remove the extra one"
    )


def test_blank_and_spaced_header_cells() -> None:
    check_header(["", "a", " ", "b", ""], "f.csv")  # blank cells may repeat
    with pytest.raises(DataError, match=r"column 'a' appears 3 times .* columns A, B, D"):
        check_header(["a", " a", "b", "a "], "f.csv")


def test_suggest_prefers_the_same_name_then_a_close_one() -> None:
    assert suggest("Data ", ["data", "Date", "other"]) == "data"
    assert suggest("Sheet1", ["sheet 2", "Sheet11"]) == "Sheet11"
    assert suggest("abc", ["xyz", "uvw"]) is None


def _semicolon(cells: list[str]) -> pd.DataFrame:
    t = pd.DataFrame({"a": cells, "b": ["1"] * len(cells)})
    t.attrs["sep"] = ";"
    return t


def test_decimal_commas_of_a_semicolon_csv() -> None:
    assert decimal_mark(_semicolon(["44,79", "-0,5", "1,5e-3", "+2,0E+3"]), ["a"], ".") == ","
    assert decimal_mark(_semicolon(["44,79", "1.5"]), ["a"], ".") == "."  # a point: as told
    assert decimal_mark(_semicolon(["44", "12"]), ["a"], ".") == "."  # no commas at all
    assert decimal_mark(_semicolon(["1,2,3"]), ["a"], ".") == "."  # not a number
    assert decimal_mark(_semicolon(["44,79"]), ["b"], ".") == "."  # only the columns named
    assert decimal_mark(_semicolon(["44,79"]), ["a"], ",") == ","
    comma = _semicolon(["44,79"])
    comma.attrs["sep"] = ","
    assert decimal_mark(comma, ["a"], ".") == "."


def test_row_numbers_without_a_record_count_from_two() -> None:
    np.testing.assert_array_equal(row_numbers(pd.DataFrame({"a": [1, 2, 3]})), [2, 3, 4])
    assert row_numbers(pd.DataFrame({"a": [1]})).dtype == np.intp


def test_csv_rows_count_blank_lines_and_the_separator_is_kept(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    path.write_bytes("\ufeffj1;x\n1;2\n\n3;4\n".encode())
    table = read_table(path)
    assert list(table.columns) == ["j1", "x"]
    np.testing.assert_array_equal(row_numbers(table), [2, 4])
    assert table.attrs["sep"] == ";"
    assert table["j1"].tolist() == ["1", "3"]
    path.write_text("j1,x\n1,2\n")
    assert read_table(path).attrs["sep"] == ","


def test_a_one_column_csv_keeps_its_name(tmp_path: Path) -> None:
    """pandas' delimiter guesser once read this as columns 'dis' and 'ance'."""
    path = tmp_path / "t.csv"
    path.write_text("distance\n1.5\n2.5\n")
    assert read_table(path)["distance"].tolist() == ["1.5", "2.5"]


@pytest.mark.parametrize(("sep", "decimal"), [(",", "."), (";", ","), ("\t", "."), ("\t", ",")])
def test_the_delimiter_is_taken_from_the_header(tmp_path: Path, sep: str, decimal: str) -> None:
    path = tmp_path / "t.csv"
    path.write_text(f"j1{sep}distance\n1{decimal}5{sep}2\n3{sep}4{decimal}25\n")
    table = read_table(path)
    assert list(table.columns) == ["j1", "distance"]
    assert table["distance"].tolist() == ["2", f"4{decimal}25"]
    assert table.attrs["sep"] == sep


def test_a_header_row_below_titles(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    path.write_text("Run 12\n\nj1,x\n1,2\n3,4\n")
    with pytest.raises(DataError) as err:
        read_table(path, is_header=_joints)
    assert str(err.value) == (
        f"{path}: row 1 ('Run 12') is not a header, row 3 is (j1, x); add --header-row 3 (or "
        "'header_row: 3' in a column map) to skip the title rows above it"
    )
    table = read_table(path, header_row=3, is_header=_joints)
    np.testing.assert_array_equal(row_numbers(table), [4, 5])
    with pytest.raises(DataError) as err:
        read_table(path, header_row=6)
    assert str(err.value) == (
        f"{path}: header row 6 named, but the file has 5 rows and none from row 6 on"
    )


def test_the_header_is_searched_for_in_the_first_rows_only(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    for row, named in ((HEADER_SEARCH, True), (HEADER_SEARCH + 1, False)):
        path.write_text("title\n" * (row - 1) + "j1,x\n1,2\n")
        if named:
            with pytest.raises(DataError, match=f"row {row} is"):
                read_table(path, is_header=_joints)
        else:  # beyond the search: the first row is taken as the header, and the file's
            # rows below it do not fit it
            with pytest.raises(DataError, match=f"row {row}: 2 cells where the header "
                                                r"\(row 1\) names 1; .*--header-row"):  # fmt: skip
                read_table(path, is_header=_joints)


@pytest.mark.parametrize(
    ("name", "content", "kw", "says"),
    [
        ("t.json", "{}", {}, "unknown file type '.json'; expected .csv, .xlsx or .parquet"),
        ("t.csv", "", {}, "the file is empty"),
        ("t.csv", " \n\n", {}, "the file is empty"),
        ("t.csv", "a\n1\n", {"sheet": "S"},
         "sheet 'S' named, but a csv file has no sheets; --sheet is for .xlsx files"),
        ("t.parquet", "x", {"header_row": 2},
         "header row 2 named, but a Parquet file has no title rows; --header-row is for .csv "
         "and .xlsx files"),
    ],
)  # fmt: skip
def test_files_robcal_cannot_read(
    tmp_path: Path, name: str, content: str, kw: dict[str, object], says: str
) -> None:
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(DataError) as err:
        read_table(path, **kw)  # type: ignore[arg-type]
    assert str(err.value) == f"{path}: {says}"


def test_a_missing_file_and_a_file_not_utf8(tmp_path: Path) -> None:
    with pytest.raises(DataError) as err:
        read_table(tmp_path / "none.csv")
    assert str(err.value) == f"{tmp_path / 'none.csv'}: no such file"
    path = tmp_path / "latin.csv"
    path.write_bytes(b"j1,x\n1,2\n3,\xe9\n")
    with pytest.raises(DataError) as err:
        read_table(path)
    assert str(err.value) == f'{path} row 3: not UTF-8 text; save the file as "CSV UTF-8"'


def test_a_parquet_file_that_is_not_one(tmp_path: Path) -> None:
    path = tmp_path / "t.parquet"
    path.write_text("not parquet\nat all")
    with pytest.raises(DataError, match=r"^.*t\.parquet: cannot read the table \([^\n]*\)$"):
        read_table(path)


def test_workbook_sheets(tmp_path: Path) -> None:
    path = tmp_path / "t.xlsx"
    with pd.ExcelWriter(path) as w:
        pd.DataFrame({"j1": [1.0, 2.0]}).to_excel(w, sheet_name="Data", index=False)
        pd.DataFrame({"n": ["note"]}).to_excel(w, sheet_name="Notes", index=False)
        pd.DataFrame().to_excel(w, sheet_name="Empty", index=False)
    with pytest.raises(DataError) as err:
        read_table(path)
    assert str(err.value) == (
        f"{path}: 2 sheets hold data ('Data', 'Notes'); name the one to read with --sheet NAME "
        "(or 'sheet:' in a column map)"
    )
    with pytest.raises(DataError) as err:
        read_table(path, sheet="data ")
    assert str(err.value) == (
        f"{path}: no sheet 'data '; the workbook has sheets 'Data', 'Notes', 'Empty'; did you "
        "mean 'Data'?"
    )
    with pytest.raises(DataError, match=r"no sheet 'zzz'; the workbook has sheets 'Data', "
                                        r"'Notes', 'Empty'$"):  # fmt: skip
        read_table(path, sheet="zzz")
    with pytest.raises(DataError) as err:
        read_table(path, sheet="Empty")
    assert str(err.value) == f"{path}: sheet 'Empty' is empty"
    table = read_table(path, sheet="Data")
    assert table["j1"].tolist() == [1.0, 2.0]
    np.testing.assert_array_equal(row_numbers(table), [2, 3])
    with pytest.raises(DataError) as err:
        read_table(path, sheet="Data", header_row=4)
    assert str(err.value) == (f"{path} sheet 'Data': header row 4 named, but the sheet has 3 rows")


def test_a_workbook_with_title_rows(tmp_path: Path) -> None:
    path = tmp_path / "t.xlsx"
    with pd.ExcelWriter(path) as w:
        pd.DataFrame([["Run 12", None], ["j1", "x"], [1.0, 2.0]]).to_excel(
            w, index=False, header=False)  # fmt: skip
    with pytest.raises(DataError, match=r"sheet 'Sheet1': row 1 \('Run 12'\) is not a header, "
                                        r"row 2 is \(j1, x\); add --header-row 2"):  # fmt: skip
        read_table(path, is_header=_joints)
    table = read_table(path, header_row=2, is_header=_joints)
    assert list(table.columns) == ["j1", "x"]
    np.testing.assert_array_equal(row_numbers(table), [3])
    one = tmp_path / "one.xlsx"
    with pd.ExcelWriter(one) as w:
        pd.DataFrame({"j1": [1.0]}).to_excel(w, sheet_name="Only", index=False)
        pd.DataFrame().to_excel(w, sheet_name="Blank", index=False)
    assert read_table(one)["j1"].tolist() == [1.0]  # the one sheet that holds data


def test_title_rows_above_a_semicolon_header(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    path.write_text("Run 12;2026-05-01\nj1;x\n1;2\n")
    with pytest.raises(DataError, match=r"row 1 \('Run 12, 2026-05-01'\) is not a header, row 2 "
                                        r"is \(j1, x\)"):  # fmt: skip
        read_table(path, is_header=_joints)


def test_a_header_row_with_nothing_below_or_only_blank_lines(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    path.write_text("Run 12\nnotes\nj1,x\n")  # the header is the last row: an empty table
    table = read_table(path, header_row=3)
    assert list(table.columns) == ["j1", "x"] and len(table) == 0
    path.write_text("Run 12\nnotes\n\n\n")  # from row 3 on only blank lines
    with pytest.raises(DataError) as err:
        read_table(path, header_row=3)
    assert str(err.value) == (
        f"{path}: header row 3 named, but the file has 4 rows and none from row 3 on"
    )
