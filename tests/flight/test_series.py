"""States CSV: a column named twice, a row with an extra or a missing field, a time that repeats
or goes back, a non-number, NaN, a quaternion off unit norm: each refused, naming the line,
counted from 1 as an editor shows it (the header is line 1; blank lines and quoted line breaks
count). The faults are generated (seeded) at random places of random valid files, and the line
each message must name is computed by the generator, independently of the reader.

Results CSVs never hold an empty cell for an overflow (only where the pixel is undefined by
design); errors of a batch name the CSV line, not the batch index; the CSV's lock heading is
read and written back; track takes a states CSV without gimbal columns."""

from __future__ import annotations

import csv
import io
import math
import re

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.flight.replay import evaluate_series
from gimbalpin.flight.series import (
    STATE_COLUMNS,
    FlightSeries,
    read_states_csv,
    write_results_csv,
)
from gimbalpin.routes.check import sample_scenarios
from rigs import mode_rig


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


def _run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _csv(rng, n, huge=()):
    """A states CSV text of ``n`` rows, and the (row, column) of each huge value."""
    cols = list(STATE_COLUMNS)
    rows = []
    for k in range(n):
        row = {c: 0.0 for c in cols}
        row.update(t=0.1 * k, z=30.0, qw=1.0, vx=2.0, gimbal_pitch=0.5)
        rows.append(row)
    placed = []
    for _ in range(len(huge)):
        k, c = int(rng.integers(0, n)), str(rng.choice(huge))
        rows[k][c] = float(rng.choice([-1, 1]) * rng.uniform(1, 1.7) * 1e308)
        placed.append((k, c))
    buf = io.StringIO()
    w = csv.DictWriter(buf, cols, lineterminator="\n")
    w.writeheader()
    w.writerows({c: repr(v) for c, v in r.items()} for r in rows)
    return buf.getvalue(), rows, placed


def test_series_never_writes_an_empty_cell_for_an_overflow(tmp_path, capsys):
    rng = np.random.default_rng(5)
    columns = ["x", "y", "vx", "vy", "vz", "wx", "wy", "wz", "gimbal_yaw_rate",
               "gimbal_pitch_rate"]
    refused = 0
    for case in range(25):
        text, rows, placed = _csv(rng, int(rng.integers(2, 12)),
                                  tuple(rng.choice(columns, size=rng.integers(1, 3))))
        src, out = tmp_path / f"in{case}.csv", tmp_path / f"out{case}.csv"
        src.write_text(text)
        code, stdout, err = _run(["series", str(src), "--point", "20", "5", "0", "--out",
                                  str(out)], capsys)
        if code == 0:
            assert _cells_defined(out)
            continue
        refused += 1
        assert code == 2 and not out.exists() and stdout == "", err
        assert len(err.strip().splitlines()) == 1, err
        m = re.search(r"line (\d+), column '(\w+)'", err)
        assert m, err
        k = int(m.group(1)) - 2  # the header is line 1
        row = rows[k]
        largest = max(row, key=lambda c: abs(row[c]))
        assert m.group(2) == largest, (err, row)
        assert (k, largest) in placed
    assert refused > 5


def _cells_defined(path):
    table = list(csv.DictReader(path.open()))
    pixel = ("image_pixel_u", "image_pixel_v", "image_pixel_velocity_u", "image_pixel_velocity_v")
    for row in table:
        behind = row["image_behind_camera"] == "1"  # flags are written 0 / 1
        for c, v in row.items():
            if v == "":
                assert behind and c in pixel, (c, row)
            else:
                assert math.isfinite(float(v)), (c, v)
    return True


def test_results_csv_cells_are_empty_only_where_the_pixel_is_undefined(tmp_path, rig):
    sc = sample_scenarios(rig, 200, seed=9)
    series = FlightSeries(np.arange(200) * 0.1, gp.StateBatch.from_states([s.state for s in sc]))
    res = evaluate_series(rig, series, [3.0, 1.0, 0.0])
    behind = res["image_behind_camera"] == 1.0
    assert 0 < behind.sum() < 200  # both kinds present
    path = write_results_csv(tmp_path / "r.csv", series, res)
    assert _cells_defined(path)
    assert len(read_states_csv(path).t) == 200


def test_a_point_that_overflows_a_series_is_named(tmp_path, capsys):
    rng = np.random.default_rng(12)
    text, _, _ = _csv(rng, 4)
    src, out = tmp_path / "in.csv", tmp_path / "o.csv"
    src.write_text(text)
    for point in (["-1.7e308", "0", "1e308"], ["1.6e308", "1.6e308", "-1.6e308"]):
        code, stdout, err = _run(["series", str(src), "--point", *point, "--out", str(out)],
                                 capsys)
        assert code == 2 and not out.exists(), err
        # refused where it is parsed (issue 22), before the CSV is read: named as typed
        assert err.startswith("gimbalpin series: error: argument --point: expected a finite "
                              "number within +-1e+09 m"), err


def write_states(path, n=6, extra=None, drop=(), pitch_at=None):
    cols = [c for c in STATE_COLUMNS if c not in drop] + list(extra or {})
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for k in range(n):
            row = dict.fromkeys(STATE_COLUMNS, 0.0)
            row.update(t=0.1 * k, z=30.0, qw=1.0, vx=2.0, gimbal_pitch=0.5)
            if pitch_at is not None and k == pitch_at[0]:
                row["gimbal_pitch"] = pitch_at[1]
            row.update({c: v[k] for c, v in (extra or {}).items()})
            w.writerow([row[c] for c in cols])
    return path


@pytest.mark.parametrize("k", [0, 3, 5])
def test_a_limit_error_names_the_csv_line_not_the_batch_index(tmp_path, capsys, k):
    path = write_states(tmp_path / "s.csv", pitch_at=(k, 3.0))
    code = main(["series", str(path), "--point", "20", "28", "0", "--out",
                 str(tmp_path / "o.csv")])
    err = capsys.readouterr().err
    assert code == 2 and f"line {k + 2}, column 'gimbal_pitch'" in err, err
    assert "[" not in err.split(":")[1] and not (tmp_path / "o.csv").exists()


def test_a_singularity_names_the_csv_line(tmp_path):
    path = tmp_path / "s.csv"
    write_states(path)
    rows = list(csv.reader(open(path)))
    q = [math.sin(math.pi / 4) * v for v in (0.0, 1.0, 0.0)] + [math.cos(math.pi / 4)]
    header = rows[0]
    for c, v in zip(("qx", "qy", "qz", "qw"), q, strict=True):
        rows[4][header.index(c)] = repr(v)  # line 5: pitch 90 deg
    csv.writer(open(path, "w", newline="")).writerows(rows)
    with pytest.raises(gp.SingularityError, match=r"\(at .*s.csv line 5\)"):
        evaluate_series(gp.Rig.default(), read_states_csv(path), [20.0, 28.0, 0.0])


def test_the_states_csv_lock_heading_is_honoured_and_reads_back(tmp_path):
    rig = mode_rig("lock", lock_yaw=0.0)
    heads = [0.5, 0.6, 0.7, -1.0, 0.0, 2.0]
    with_lock = read_states_csv(write_states(tmp_path / "l.csv", extra={"lock_yaw": heads}))
    assert with_lock.states.lock_yaw.tolist() == heads
    res = evaluate_series(rig, with_lock, [20.0, 28.0, 0.0])
    plain = evaluate_series(rig, read_states_csv(write_states(tmp_path / "p.csv")),
                            [20.0, 28.0, 0.0])
    assert not np.allclose(res["point_velocity_camera_x"], plain["point_velocity_camera_x"])
    for k in range(len(heads)):  # the reference path with each state's heading
        m = gp.camera_motion(rig, with_lock.states[k])
        assert abs(res["point_velocity_camera_x"][k]
                   - gp.point_velocity(m, [20.0, 28.0, 0.0])[0]) < 1e-12
    out = tmp_path / "o.csv"
    assert main(["series", str(tmp_path / "l.csv"), "--point", "20", "28", "0", "--out",
                 str(out)]) == 0
    back = read_states_csv(out)  # a results CSV reads back, its lock heading with it
    assert back.states.lock_yaw.tolist() == heads
    flags = {r["image_outside_image"] for r in csv.DictReader(open(out))}
    assert flags <= {"0", "1"}


def test_track_takes_a_states_csv_without_gimbal_columns(tmp_path, capsys):
    drop = ("gimbal_yaw", "gimbal_pitch", "gimbal_yaw_rate", "gimbal_pitch_rate")
    path = write_states(tmp_path / "s.csv", n=20, drop=drop)
    with pytest.raises(gp.InputFileError, match="missing column"):
        read_states_csv(path)  # the gimbal's actual state is required by default
    assert main(["track", str(path), "--target", "20", "28", "0", "--out",
                 str(tmp_path / "t.csv")]) == 0, capsys.readouterr().err
