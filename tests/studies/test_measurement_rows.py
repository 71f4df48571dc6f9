"""The rows of a measurement file (pm2e_pin.studies.measurement_rows): comments, lines and columns of
CSV and JSON lines, and each problem named by file, line and column."""
from __future__ import annotations

import json

import pytest

from pm2e_pin.studies.measurement_rows import MeasurementError, csv_rows, file_text, json_rows


def test_csv_rows_keep_comments_skip_blank_lines_and_number_lines_from_the_top():
    text = "# SYNTHETIC\n\n# seed 2\nid, pose ,dx.x [mm]\n a ,I-a,5\n\nb,\"x=0.1,y=0.2\",-3\n"
    rows, comments = csv_rows(text, "d.csv")
    assert comments == ["SYNTHETIC", "seed 2"]
    assert rows == [(5, {"id": "a", "pose": "I-a", "dx.x [mm]": "5"}),
                    (7, {"id": "b", "pose": "x=0.1,y=0.2", "dx.x [mm]": "-3"})]


def test_json_rows_are_the_same_records_with_their_lines():
    records = [{"id": "a", "dx.x [mm]": 5, "after.x [N]": None}, {"id": "b", "dx.x [mm]": -3.5e-3}]
    rows, comments = json_rows("\n".join(json.dumps(r) for r in records[:1]) + "\n\n" + json.dumps(records[1]), "d")
    assert comments == []
    assert rows == [(1, {"id": "a", "dx.x [mm]": 5, "after.x [N]": ""}), (3, {"id": "b", "dx.x [mm]": -3.5e-3})]


@pytest.mark.parametrize("text, where, problem", [
    ("id,id\n1,2\n", "line 1, column 2", "column 'id' given twice"),
    ("# c\nid,x\n1,2,3\n", "line 3", "3 values for the 2 columns"),
    ("id,x\n1,2\n3", "line 3", "the last line has no end of line"),
    ("id,x\n1,\"2\n", "line 2", "ends inside a quoted value"),
    ("# only a comment\n", None, "has no header line"),
])
def test_a_csv_problem_names_the_line_and_column(text, where, problem):
    with pytest.raises(MeasurementError) as exc:
        csv_rows(text, "d.csv")
    assert exc.value.element == where and problem in exc.value.problem


@pytest.mark.parametrize("text, where, problem", [
    ('{"a": 1}\n{"a": 1, "a": 2}\n', "line 2, column 'a'", "given twice"),
    ('{"a": [1, 2]}\n', "line 1, column 'a'", "not an array"),
    ('[1, 2]\n', "line 1", "a JSON lines record is an object"),
    ('{"a": 1e999}\n', "line 1, column 7", "overflows a float"),
    ('{"a": NaN}\n', "line 1, column 7", "NaN is not a finite number"),
    ('{"a": -Infinity}\n', "line 1, column 7", "-Infinity is not a finite number"),
    ('{not json\n', "line 1", "not JSON"),
])
def test_a_json_lines_problem_names_the_line_and_column(text, where, problem):
    with pytest.raises(MeasurementError) as exc:
        json_rows(text, "d.jsonl")
    assert exc.value.element == where and problem in exc.value.problem


def test_file_text_skips_a_byte_order_mark_and_refuses_non_utf8_and_nul_by_position():
    assert file_text("\ufeffid,x\n".encode(), "d") == "id,x\n"
    with pytest.raises(MeasurementError, match="not UTF-8 text") as exc:
        file_text(b"id,x\n1,\xff\n", "d")
    assert exc.value.element == "line 2, column 3"
    with pytest.raises(MeasurementError, match="a NUL character") as exc:
        file_text(b"id\n\x00\n", "d")
    assert exc.value.element == "line 2, column 1"
