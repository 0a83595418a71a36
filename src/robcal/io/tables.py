"""Reading the cells of a table file: CSV (its delimiter and decimal mark), Excel and Parquet.

:func:`read_table` gives the table of a measurement, pose or pair file as text cells (CSV) or
objects (XLSX, Parquet), with each row's number as a spreadsheet shows it
(:func:`row_numbers`) and its header checked: a header naming a column twice is refused, and
title rows above it are skipped when told (``header_row``) or named when seen (a later row that
holds the joint columns). A ``;``-separated CSV is what European Excel writes, with decimal
commas; :func:`decimal_mark` tells its numbers' mark from the cells.
"""

from __future__ import annotations

import csv
import difflib
import io
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal.errors import DataError

FloatArray = NDArray[np.float64]

FORMATS = {".csv": "csv", ".txt": "csv", ".xlsx": "xlsx", ".parquet": "parquet", ".pq": "parquet"}


def read_table(
    path: Path,
    sheet: str | None = None,
    header_row: int = 1,
    is_header: Callable[[list[str]], bool] | None = None,
) -> Any:
    """The table of ``path`` as text cells (CSV) or objects (XLSX), its header checked.

    Parameters
    ----------
    path : Path
    sheet : str, optional
        The sheet of a workbook.
    header_row : int
        The row (as a spreadsheet numbers them, from 1) holding the column names; the rows above
        it (titles, a date) are not read.
    is_header : callable, optional
        Whether a row's cells look like the header (they name the joint columns). When row
        ``header_row`` = 1 does not and a later row of the first :data:`HEADER_SEARCH` does, the
        file is refused with that row named (``--header-row N``).

    Raises
    ------
    DataError
        For an unknown suffix, a missing or empty file, a file that is not UTF-8, an unknown
        sheet, several sheets holding data and no ``sheet``, a header naming a column twice, or
        title rows above the header.
    """
    import pandas as pd

    kind = FORMATS.get(path.suffix.lower())
    if kind is None:
        raise DataError(
            f"{path}: unknown file type {path.suffix!r}; expected .csv, .xlsx or .parquet"
        )
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    if sheet is not None and kind != "xlsx":
        raise DataError(f"{path}: sheet {sheet!r} named, but a {kind} file has no sheets; "
                        "--sheet is for .xlsx files")  # fmt: skip
    if header_row != 1 and kind == "parquet":
        raise DataError(f"{path}: header row {header_row} named, but a Parquet file has no "
                        "title rows; --header-row is for .csv and .xlsx files")  # fmt: skip
    if path.stat().st_size == 0:
        raise DataError(f"{path}: the file is empty")
    try:
        if kind == "csv":
            return _read_csv(path, header_row, is_header)
        if kind == "xlsx":
            return _read_xlsx(path, sheet, header_row, is_header)
        table = pd.read_parquet(path)
    except DataError:
        raise
    except Exception as exc:  # the reader's own message, on one line
        raise DataError(f"{path}: cannot read the table ({exc})".replace("\n", " ")) from None
    check_header([str(c) for c in table.columns], str(path))
    return table


#: Rows searched for the header when row 1 does not look like it.
HEADER_SEARCH = 30


def _title_rows(
    rows: list[list[str]],
    header_row: int,
    is_header: Callable[[list[str]], bool] | None,
    where: str,
) -> None:
    """Refuse title rows above the header: row 1 is not a header but a later row is."""
    if is_header is None or header_row != 1 or not rows or is_header(rows[0]):
        return
    for k, cells in enumerate(rows[1:HEADER_SEARCH], start=2):
        if is_header(cells):
            names = ", ".join(c for c in cells if c)
            title = ", ".join(c for c in rows[0] if c)
            raise DataError(f"{where}: row 1 ({title!r}) is not a header, row {k} is ({names}); "
                            f"add --header-row {k} (or 'header_row: {k}' in a column map) to "
                            "skip the title rows above it")  # fmt: skip


def _csv_rows(lines: list[str]) -> list[list[str]]:
    """The cells of CSV ``lines``, each split at its own :func:`delimiter`."""
    return [
        [c.strip() for c in next(csv.reader([line], delimiter=delimiter(line)), [])]
        for line in lines
    ]


def _read_csv(
    path: Path, header_row: int = 1, is_header: Callable[[list[str]], bool] | None = None
) -> Any:
    import pandas as pd

    data = path.read_bytes()
    try:  # utf-8-sig: a byte order mark (Excel's "CSV UTF-8") is not part of the first name
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        row = data[: exc.start].count(b"\n") + 1
        raise DataError(f"{path} row {row}: not UTF-8 text; save the file as "
                        "\"CSV UTF-8\"") from None  # fmt: skip
    if not text.strip():
        raise DataError(f"{path}: the file is empty")
    lines = text.splitlines(keepends=True)
    _title_rows(_csv_rows(lines[:HEADER_SEARCH]), header_row, is_header, str(path))
    if header_row > len(lines) or not "".join(lines[header_row - 1 :]).strip():
        raise DataError(f"{path}: header row {header_row} named, but the file has "
                        f"{len(lines)} rows and none from row {header_row} on")  # fmt: skip
    text = "".join(lines[header_row - 1 :])
    first = next((line for line in text.splitlines() if line.strip()), "")
    sep = delimiter(first)

    def read(**kw: Any) -> Any:
        options = {"dtype": str, "keep_default_na": False, "skipinitialspace": True} | kw
        try:
            return pd.read_csv(io.StringIO(text), sep=sep, **options)
        except pd.errors.ParserError as exc:  # rows of more cells than the header has
            found = re.search(r"Expected (\d+) fields in line (\d+), saw (\d+)", str(exc))
            if found is None:
                raise
            n, line, cells = (int(g) for g in found.groups())
            raise DataError(
                f"{path} row {line + header_row - 1}: {cells} cells where the header (row "
                f"{header_row}) names {n}; if the header is below title rows, name its row "
                "with --header-row (or 'header_row:' in a column map)"
            ) from None

    header = read(header=None, nrows=1)  # the names as written (pandas renames repeats)
    where = str(path) if header_row == 1 else f"{path} (header row {header_row})"
    check_header([str(c) for c in header.iloc[0]] if len(header) else [], where)
    # Blank lines carry no pose, but they count when a spreadsheet numbers the rows: keep
    # each remaining row's own number (header = row 1).
    table = read(skip_blank_lines=False)
    empty = table.isna().to_numpy() | (table.astype(str).apply(lambda c: c.str.strip()) == "")
    filled = ~empty.all(axis=1)
    rows = np.flatnonzero(filled.to_numpy()) + 1 + header_row
    table = table[filled.to_numpy()].reset_index(drop=True)
    table.attrs["rows"] = rows
    table.attrs["sep"] = sep
    return table


def delimiter(header: str) -> str:
    """The delimiter of a CSV file from its header line: ``;`` where the line holds one (the
    files of a decimal-comma locale), else a tab where it holds one, else ``,``. Chosen from
    those three only: a guesser that may pick any character splits a lone column name at one
    of its letters."""
    if ";" in header:
        return ";"
    if "\t" in header:
        return "\t"
    return ","


def _read_xlsx(
    path: Path,
    sheet: str | None,
    header_row: int = 1,
    is_header: Callable[[list[str]], bool] | None = None,
) -> Any:
    import pandas as pd

    with pd.ExcelFile(path) as book:
        sheets = [str(s) for s in book.sheet_names]
        if sheet is not None and sheet not in sheets:
            hint = suggest(sheet, sheets)
            raise DataError(f"{path}: no sheet {sheet!r}; the workbook has sheets "
                            + ", ".join(repr(s) for s in sheets)
                            + (f"; did you mean {hint!r}?" if hint else ""))  # fmt: skip
        raw = {
            name: pd.read_excel(book, sheet_name=name, header=None, dtype=object)
            for name in ([sheet] if sheet is not None else sheets)
        }
        full = [name for name, frame in raw.items() if frame.notna().to_numpy().any()]
        if sheet is None and len(full) > 1:
            raise DataError(f"{path}: {len(full)} sheets hold data ("
                            + ", ".join(repr(s) for s in full)
                            + "); name the one to read with --sheet NAME (or 'sheet:' in a "
                            "column map)")  # fmt: skip
        chosen = sheet if sheet is not None else (full[0] if full else sheets[0])
        frame = raw[chosen]
        if not frame.notna().to_numpy().any():
            raise DataError(f"{path}: sheet {chosen!r} is empty")
        cells = [["" if pd.isna(v) else str(v).strip() for v in row] for row in frame.to_numpy()]
        where = f"{path} sheet {chosen!r}"
        _title_rows(cells[:HEADER_SEARCH], header_row, is_header, where)
        if header_row > len(cells):
            raise DataError(f"{where}: header row {header_row} named, but the sheet has "
                            f"{len(cells)} rows")  # fmt: skip
        check_header(cells[header_row - 1], where)
        table = pd.read_excel(book, sheet_name=chosen, dtype=object, skiprows=header_row - 1)
        table.attrs["rows"] = np.arange(len(table)) + 1 + header_row
        return table


def _column_letter(index: int) -> str:
    """The spreadsheet letter of column ``index`` (0 -> A, 26 -> AA)."""
    letters = ""
    index += 1
    while index:
        index, rest = divmod(index - 1, 26)
        letters = chr(ord("A") + rest) + letters
    return letters


def check_header(header: Sequence[str], where: str) -> None:
    """Refuse a header (row 1) that names a column twice."""
    seen: dict[str, list[int]] = {}
    for i, name in enumerate(header):
        if name.strip():
            seen.setdefault(name.strip(), []).append(i)
    for name, places in seen.items():
        if len(places) > 1:
            at = ", ".join(_column_letter(i) for i in places)
            raise DataError(f"{where}: column '{name}' appears {len(places)} times in the header "
                            f"(row 1, columns {at}); rename or remove the extra one")  # fmt: skip


def suggest(name: str, candidates: Sequence[str]) -> str | None:
    """The candidate ``name`` was probably meant as: the same but for case and spacing, else a
    close spelling."""
    key = name.strip().lower()
    same = [c for c in candidates if c.strip().lower() == key and c != name]
    if same:
        return same[0]
    close = difflib.get_close_matches(key, [c.lower() for c in candidates], n=1, cutoff=0.8)
    return next((c for c in candidates if close and c.lower() == close[0]), None)


def row_numbers(table: Any) -> NDArray[np.intp]:
    """Each table row's number in the file as a spreadsheet shows it (header = row 1; blank
    lines of a CSV counted)."""
    return np.asarray(table.attrs.get("rows", np.arange(2, len(table) + 2)), dtype=np.intp)


#: A number written with a decimal comma (``44,79``, ``-0,5``, ``1,5e-3``).
COMMA_DECIMAL = re.compile(r"[+-]?\d*,\d+([eE][+-]?\d+)?")


def decimal_mark(table: Any, columns: Sequence[str], decimal: str) -> str:
    """The decimal mark to read ``columns`` of ``table`` with: ``decimal``, except that a
    ``;``-separated CSV (European Excel) whose numbers in ``columns`` are written with decimal
    commas (and none with a point) is read with ``","``."""
    if decimal != "." or table.attrs.get("sep") != ";":
        return decimal
    cells = [str(v).strip() for c in columns for v in table[c]]
    commas = sum(1 for v in cells if COMMA_DECIMAL.fullmatch(v))
    points = sum(1 for v in cells if "." in v)
    return "," if commas and not points else decimal


def numbers(table: Any, column: str, where: str, unit: str, decimal: str = ".") -> FloatArray:
    """Column ``column`` as floats; missing or non-numeric cells raise with row and column."""
    import pandas as pd

    raw = table[column]
    kind = _not_numbers(raw.dtype)
    if kind:
        raise DataError(f"{where}, column '{column}': holds {kind} (dtype {raw.dtype}), not "
                        f"numbers; expected a number in {unit}")  # fmt: skip
    if decimal == ",":
        raw = raw.astype(str).str.replace(",", ".", regex=False)
    values: FloatArray = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=np.float64)
    for i in np.flatnonzero(~np.isfinite(values)):
        cell = raw.iloc[i]
        text = "" if cell is None else str(cell).strip()
        row = int(row_numbers(table)[i])
        if text == "" or text.lower() in ("nan", "na", "n/a", "none", "null"):
            raise DataError(f"{where} row {row}, column '{column}': missing value; "
                            f"expected a number in {unit}")  # fmt: skip
        comma = (
            "; if the file writes decimal commas, add --decimal , (or 'decimal: ,' in a column map)"
            if decimal == "." and COMMA_DECIMAL.fullmatch(text)
            else ""
        )
        raise DataError(f"{where} row {row}, column '{column}': {text!r} is not a number; "
                        f"expected a number in {unit}{comma}")  # fmt: skip
    return values


def _not_numbers(dtype: Any) -> str | None:
    """What a column of ``dtype`` holds when it cannot be numbers (dates, durations, true or
    false), else None; a column of text cells is checked cell by cell instead."""
    import pandas as pd

    types = pd.api.types
    if types.is_datetime64_any_dtype(dtype):
        return "dates and times"
    if types.is_timedelta64_dtype(dtype):
        return "durations"
    if types.is_bool_dtype(dtype):
        return "true/false values"
    return None


def require_columns(names: Sequence[str], wanted: Sequence[str], where: str) -> None:
    """Refuse a file without one of the ``wanted`` columns, suggesting a near name."""
    missing = [c for c in dict.fromkeys(wanted) if c not in names]
    if missing:
        hints = [(c, suggest(c, names)) for c in missing]
        meant = ", ".join(f"{h!r}" + (f" for {c!r}" if len(missing) > 1 else "")
                          for c, h in hints if h)  # fmt: skip
        raise DataError(f"{where}: missing column(s) {', '.join(missing)}; "
                        f"the file has {', '.join(names)}"
                        + (f"; did you mean {meant}?" if meant else ""))  # fmt: skip


def write_table(frame: Any, path: Path, kind: str) -> Path:
    """Write the pandas ``frame`` to ``path`` as ``kind`` (a value of :data:`FORMATS`): CSV with
    ten significant digits, or XLSX or Parquet; returns ``path``."""
    if kind == "csv":
        frame.to_csv(path, index=False, float_format="%.10g")
    elif kind == "xlsx":
        frame.to_excel(path, index=False)
    else:
        frame.to_parquet(path, index=False)
    return path
