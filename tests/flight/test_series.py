"""States CSV: a column named twice, a row with an extra or a missing field, a time that repeats
or goes back, a non-number, NaN, a quaternion off unit norm: each refused, naming the line,
counted from 1 as an editor shows it (the header is line 1; blank lines and quoted line breaks
count). The faults are generated (seeded) at random places of random valid files, and the line
each message must name is computed by the generator, independently of the reader."""

from __future__ import annotations

import re

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.flight.series import STATE_COLUMNS, read_states_csv


def _valid_rows(rng, n):
    rows = []
    t = 0.0
    for _ in range(n):
        t += float(rng.uniform(0.001, 0.2))
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        row = [t, *rng.normal(0, 10, 3), *q, *rng.normal(0, 3, 6), float(rng.uniform(-1, 1)),
               float(rng.uniform(0, 1)), *rng.normal(0, 1, 2)]
        rows.append([repr(float(x)) for x in row])
    return rows


def _layout(rng, header, rows):
    """The file's lines (blank lines sprinkled in) and the line number of each data row."""
    lines, numbers = [",".join(header)], []
    for row in rows:
        while rng.random() < 0.15:
            lines.append("")
        lines.append(",".join(row))
        numbers.append(len(lines))
    return lines, numbers


FAULTS = ("duplicate column", "extra field", "missing field", "time repeats", "time goes back",
          "not a number", "nan", "quaternion", "extra column is fine")


def _case(rng, fault):
    """(file text, expected message regex) of a file with ``fault`` at a random place."""
    n = int(rng.integers(2, 30))
    header = list(STATE_COLUMNS)
    extra = str(rng.choice(["note", "speed", ""])) if rng.random() < 0.5 else None
    if extra is not None:
        header.append(extra)
    rows = _valid_rows(rng, n)
    if extra is not None:
        for r in rows:
            r.append("1")
    order = rng.permutation(len(header))
    header = [header[i] for i in order]
    rows = [[r[i] for i in order] for r in rows]
    k = int(rng.integers(0, n))
    col = str(rng.choice(STATE_COLUMNS))
    j = header.index(col)
    if fault == "duplicate column":
        at = int(rng.integers(0, len(header) + 1))
        header.insert(at, col)
        for r in rows:
            r.insert(at, r[j])  # a copy of the value (the original is still at j here)
        a, b = sorted((at, j if at > j else j + 1))  # where the two now are
        lines, _ = _layout(rng, header, rows)
        return lines, rf"line 1: the column '{col}' is named twice \(fields {a + 1} and {b + 1}\)"
    if fault in ("extra field", "missing field"):
        if fault == "extra field":
            rows[k].insert(int(rng.integers(0, len(rows[k]) + 1)), "0.5")
        else:
            del rows[k][int(rng.integers(0, len(rows[k])))]
        lines, numbers = _layout(rng, header, rows)
        word = "an extra field" if fault == "extra field" else "a missing field"
        return lines, (rf"line {numbers[k]}: {len(rows[k])} fields where the header has "
                       rf"{len(header)} \({word}\?\)")
    ti = header.index("t")
    if fault in ("time repeats", "time goes back"):
        k = max(k, 1)
        prev = float(rows[k - 1][ti])
        rows[k][ti] = repr(prev if fault == "time repeats" else prev - float(rng.uniform(0, 5)))
        for m in range(k + 1, n):  # later rows still increase: the first fault is named
            rows[m][ti] = repr(prev + 0.1 * m)
        lines, numbers = _layout(rng, header, rows)
        how = "repeats" if fault == "time repeats" else "goes back to"
        return lines, (rf"line {numbers[k]}, column 't': time {how} .* on line "
                       rf"{numbers[k - 1]}; times must increase")
    if fault == "not a number":
        rows[k][j] = str(rng.choice(["abc", "", "1,5", "1.2.3", "0x10", "--1"]))
        if rows[k][j] == "1,5":
            rows[k][j] = '"1,5"'
        lines, numbers = _layout(rng, header, rows)
        return lines, rf"line {numbers[k]}, column '{col}': not a number"
    if fault == "nan":
        rows[k][j] = str(rng.choice(["nan", "inf", "-inf", "NaN", "Infinity"]))
        lines, numbers = _layout(rng, header, rows)
        return lines, rf"line {numbers[k]}, column '{col}': NaN or infinity"
    if fault == "quaternion":
        qi = header.index("qw")
        rows[k][qi] = repr(float(rows[k][qi]) + float(rng.choice([-1, 1])) * rng.uniform(0.1, 3))
        lines, numbers = _layout(rng, header, rows)
        return lines, rf"line {numbers[k]}, columns qx, qy, qz, qw: expected a unit quaternion"
    lines, numbers = _layout(rng, header, rows)
    return lines, None


def test_generated_faults_name_their_line(tmp_path):
    rng = np.random.default_rng(21)
    path = tmp_path / "s.csv"
    for case in range(180):
        fault = FAULTS[case % len(FAULTS)]
        lines, expected = _case(rng, fault)
        newline = "\r\n" if rng.random() < 0.3 else "\n"
        path.write_text(newline.join(lines) + newline, newline="")
        if expected is None:
            series = read_states_csv(path)
            assert len(series.t) == len([ln for ln in lines[1:] if ln]), fault
            continue
        with pytest.raises(gp.InputFileError) as info:
            read_states_csv(path)
        assert re.search(expected, str(info.value)), (fault, expected, str(info.value))
        assert str(info.value).startswith(f"{path}: "), str(info.value)


def test_a_quoted_line_break_counts_as_a_line(tmp_path):
    rows = _valid_rows(np.random.default_rng(0), 3)
    header = [*STATE_COLUMNS, "note"]
    text = (",".join(header) + "\n" + ",".join(rows[0]) + ',"two\nlines"\n'
            + ",".join(rows[1]) + ",x\n" + ",".join(rows[2][:-1]) + ",abc,y\n")
    path = tmp_path / "q.csv"
    path.write_text(text)
    with pytest.raises(gp.InputFileError, match="line 5, column 'gimbal_pitch_rate': not a "
                                                "number"):
        read_states_csv(path)


def test_the_cli_says_it_in_one_line_and_writes_nothing(tmp_path, capsys):
    rng = np.random.default_rng(4)
    out = tmp_path / "o.csv"
    for fault in FAULTS[:-1]:
        lines, expected = _case(rng, fault)
        path = tmp_path / "s.csv"
        path.write_text("\n".join(lines) + "\n")
        assert main(["series", str(path), "--point", "1", "2", "0", "--out", str(out)]) == 2
        o, err = capsys.readouterr()
        assert o == "" and len(err.strip().splitlines()) == 1, err
        assert re.search(expected, err), (expected, err)
        assert not out.exists() and list(tmp_path.iterdir()) == [path]
