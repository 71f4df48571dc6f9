"""``pm2e validate``: data files that are not what they claim (binary, endless, cut short, nested,
numbers beyond the floats or not written in digits) and bad options, each refused with one line
that names the file, the line and the column (or the option), exit 2; a UTF-8 byte order mark is
skipped."""
from __future__ import annotations

import csv
import io
import json
import os

import pytest
from conftest import MODELS, ROOT
from support import Case, assert_one_line, pm2e

MODEL = MODELS / "mechanism_III.urdf"
EXAMPLE = (ROOT / "examples/validation/mechanism_III.csv").read_text()
FIRST = ",0.0125,"  # the first eps_dphi cell: line 7, after 17 columns
assert FIRST in EXAMPLE


def _records() -> list[dict]:
    """The example's records as JSON lines objects (numbers as numbers)."""
    lines = [line for line in EXAMPLE.splitlines() if not line.startswith("#")]
    out = []
    for row in csv.DictReader(io.StringIO("\n".join(lines))):
        out.append({k: (float(v) if k.split(" ")[0] not in ("id", "model", "pose", "ee", "displacement", "source")
                        else v) for k, v in row.items()})
    return out


def jsonl(records=None) -> str:
    return "".join(json.dumps(r) + "\n" for r in (records or _records()))


def data(name: str, text: str | bytes):
    """A data file of that text in the test's folder."""
    def write(tmp_path):
        path = tmp_path / name
        path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
        return path
    return write


def _validate(file, *options):
    return lambda t: ["validate", MODEL, file(t) if callable(file) else file, "--ignore", "rz", *options]


def _jsonl_with(text: str):
    """The first JSON line with its eps_f value replaced by ``text``."""
    first = jsonl().splitlines()[0]
    assert '"eps_f [N]": 0.01' in first
    return first.replace('"eps_f [N]": 0.01', f'"eps_f [N]": {text}') + "\n"


EPS_F = jsonl().splitlines()[0].index('"eps_f [N]": 0.01') + len('"eps_f [N]": ') + 1
CUT = EXAMPLE.index("\n", EXAMPLE.index("III-b")) - 20  # inside the quoted source of a record of III-b
CUT_LINE = EXAMPLE[:CUT].count("\n") + 1
SHORT = EXAMPLE.rindex(",imposed,", 0, CUT) + 30  # within the numbers of the same record
JSON_CUT = jsonl().index('"source": "', jsonl().index("\n")) + 20  # in the second record's source

CASES = [
    # ------------------------------------------------------------------ not text, or endless
    Case("files", "/dev/zero", _validate("/dev/zero"), 2, r"^pm2e: error: /dev/zero: larger than 16 MiB: not a "
         r"measurement file$"),
    Case("files", "/dev/urandom", _validate("/dev/urandom"), 2, r"/dev/urandom: larger than 16 MiB"),
    Case("files", "16 MiB and one byte", _validate(data("big.csv", EXAMPLE + " " * ((16 << 20) + 1 - len(EXAMPLE)))),
         2, r"big\.csv: larger than 16 MiB: not a measurement file$"),
    Case("files", "NUL bytes", _validate(data("nul.csv", EXAMPLE.replace(FIRST, ",0.01\x0025,", 1))), 2,
         r"nul\.csv: line 7, column 116: a NUL character: a data file is text$"),
    Case("files", "not UTF-8", _validate(data("latin.csv", EXAMPLE.replace("III-a", "III-\xe9", 1).encode("latin-1"))),
         2, r"latin\.csv: line 7, column 5: not UTF-8 text \(byte 0xe9\)$"),
    Case("files", "binary", _validate(data("bin.csv", bytes(range(128, 256)) * 4)), 2,
         r"bin\.csv: line 1, column 1: not UTF-8 text \(byte 0x80\)$"),
    # ------------------------------------------------------------------ CSV cut short or malformed
    Case("CSV", "cut inside a quoted value", _validate(data("cut.csv", EXAMPLE[:CUT])), 2,
         rf"cut\.csv: line {CUT_LINE}: the file ends inside a quoted value: is it cut short\?$"),
    Case("CSV", "cut inside the numbers", _validate(data("short.csv", EXAMPLE[:SHORT])), 2,
         rf"short\.csv: line {CUT_LINE}: \d+ values for the 22 columns of the header; the last line has no end of "
         r"line: is the file cut short\?$"),
    Case("CSV", "a field beyond csv's limit", _validate(data("wide.csv", EXAMPLE.replace("III-a", "x" * 200000, 1))),
         2, r"wide\.csv: line 7: not CSV \(field larger than field limit \(131072\)\)$"),
    Case("CSV", "1_000", _validate(data("u.csv", EXAMPLE.replace(FIRST, ",1_000,", 1))), 2,
         r"u\.csv: line 7, column 'eps_dphi \[rad\]': '1_000' is not a number$"),
    Case("CSV", "full-width digits", _validate(data("w.csv", EXAMPLE.replace(FIRST, ",\uff10.\uff10\uff11,", 1))), 2,
         r"w\.csv: line 7, column 'eps_dphi \[rad\]': '\uff10.\uff10\uff11' is not a number$"),
    Case("CSV", "inf", _validate(data("i.csv", EXAMPLE.replace(FIRST, ",inf,", 1))), 2,
         r"i\.csv: line 7, column 'eps_dphi \[rad\]': 'inf' is not finite$"),
    Case("CSV", "400 digits", _validate(data("d.csv", EXAMPLE.replace(FIRST, "," + "9" * 400 + ",", 1))), 2,
         r"d\.csv: line 7, column 'eps_dphi \[rad\]': '9{37}\.\.\.' overflows a float \(beyond 1\.8e\+308\)$"),
    Case("CSV", "overflows in SI units", _validate(data("k.csv", EXAMPLE.replace("eps_f [N]", "eps_f [kN]").replace(
        ',0.01,"synthetic', ',1e307,"synthetic', 1))), 2,
        r"k\.csv: line 7, column 'eps_f \[kN\]': '1e\+307 kN' overflows a float in SI units$"),
    # ------------------------------------------------------------------ JSON lines
    Case("JSON lines", "nested deeply", _validate(data("deep.jsonl", "[" * 100000 + "]" * 100000 + "\n")), 2,
         r"deep\.jsonl: line 1: nested too deeply: a record is one flat object$"),
    Case("JSON lines", "a value nested deeply", _validate(data("deep2.jsonl", jsonl().splitlines()[0][:-1] +
                                                               ', "note": ' + "[" * 100000 + "]" * 100000 + "}\n")),
         2, r"deep2\.jsonl: line 1: nested too deeply"),
    Case("JSON lines", "an array value", _validate(data("a.jsonl", jsonl().splitlines()[0][:-1] + ', "note": [1]}\n')),
         2, r"a\.jsonl: line 1, column 'note': a value is a number, a string or null, not an array$"),
    Case("JSON lines", "an integer of 5000 digits", _validate(data("h.jsonl", _jsonl_with("1" * 5000))), 2,
         rf"h\.jsonl: line 1, column {EPS_F}: the number 111111111111\.\.\. \(5000 characters\) overflows a float"),
    Case("JSON lines", "an integer of 400 digits", _validate(data("h4.jsonl", _jsonl_with("1" * 400))), 2,
         rf"h4\.jsonl: line 1, column {EPS_F}: the number 111111111111\.\.\. \(400 characters\) overflows a float"),
    Case("JSON lines", "1e400", _validate(data("e.jsonl", _jsonl_with("1e400"))), 2,
         rf"e\.jsonl: line 1, column {EPS_F}: the number 1e400 overflows a float \(beyond 1\.8e\+308\)$"),
    Case("JSON lines", "a key twice", _validate(data("k.jsonl", jsonl().splitlines()[0][:-1] + ', "id": "x"}\n')), 2,
         r"k\.jsonl: line 1, column 'id': given twice$"),
    Case("JSON lines", "cut short", _validate(data("c.jsonl", jsonl()[:JSON_CUT])), 2,
         r"c\.jsonl: line 2: not JSON \(Unterminated string starting at, column \d+\)$"),
    # ------------------------------------------------------------------ options
    Case("options", "--power --draws -5", _validate(ROOT / "examples/validation/mechanism_III.csv", "--power",
                                                    "--draws", "-5"), 2,
         r"^pm2e: error: --draws: -5: give at least 1 resampled data set per size$"),
    Case("options", "--power --draws 0", _validate(ROOT / "examples/validation/mechanism_III.csv", "--power",
                                                   "--draws", "0"), 2, r"^pm2e: error: --draws: 0: give at least 1"),
    Case("options", "--power --seed -1", _validate(ROOT / "examples/validation/mechanism_III.csv", "--power",
                                                   "--seed", "-1"), 2,
         r"^pm2e: error: --seed: -1: a seed is a whole number >= 0$"),
    Case("options", "--models empty", _validate(ROOT / "examples/validation/mechanism_III.csv", "--models", ""), 2,
         r"^pm2e: error: --models: is empty: give a value, or leave the option out$"),
    Case("options", "--models bogus", _validate(ROOT / "examples/validation/mechanism_III.csv", "--models", "bogus"),
         2, r"^pm2e: error: --models: unknown model 'bogus'"),
]
if not os.path.exists("/dev/zero"):  # pragma: no cover - not a POSIX system
    CASES = [c for c in CASES if not c.id.startswith("/dev/")]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.kind}: {c.id}")
def test_bad_input_gives_one_line(case, tmp_path, capfd):
    assert_one_line(case, tmp_path, capfd)


@pytest.mark.parametrize("name, text", [("bom.csv", "\ufeff" + EXAMPLE), ("bom.jsonl", "\ufeff" + jsonl())])
def test_a_byte_order_mark_is_skipped(tmp_path, capfd, name, text):
    """A UTF-8 BOM (Excel's CSV) was a column-count error: the same report as without it."""
    plain = tmp_path / ("plain" + name[3:])
    plain.write_text(text[1:])
    (tmp_path / name).write_text(text)
    code, with_bom, err = pm2e(capfd, "validate", MODEL, tmp_path / name, "--ignore", "rz", "--json")
    assert code == 0 and err == [], err
    code, without, err = pm2e(capfd, "validate", MODEL, plain, "--ignore", "rz", "--json")
    report, expected = json.loads("\n".join(with_bom)), json.loads("\n".join(without))
    assert report["filter"] == expected["filter"] and report["models"] == expected["models"]
