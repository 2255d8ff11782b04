"""Non-finite output (``gimbalpin.checks.results``): finite but huge inputs overflow inside the
computation; no writer may then print Infinity/NaN (velocity --json, text) or write NaNs into a
page (view --html): the result is an error naming the input, nothing is written. Values undefined
by design (the pixel of a point behind the camera: a JSON null) stay. The guards themselves, on
generated results and rows. (The states CSV's side of this: tests/flight/test_series.py.)

The inputs are generated (seeded): random fields of a state file set to random magnitudes up to
the float range's end, the others ordinary."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.checks.results import (
    ensure_finite,
    ensure_finite_rows,
    first_non_finite,
    largest_input,
)
from gimbalpin.cli import main

VECTORS = ("body.position", "body.linear_velocity", "body.angular_velocity", "point.position",
           "point.velocity")


SCALARS = ("gimbal.yaw_rate", "gimbal.pitch_rate")


NAN_TOKEN = re.compile(r"\b(nan|inf|infinity)\b", re.IGNORECASE)


def _strict_json(text):
    def refuse(token):
        raise AssertionError(f"a non-finite JSON token: {token}")

    return json.loads(text, parse_constant=refuse)


def _state(rng, huge_fields):
    """A state file (dict) with ``huge_fields`` set to magnitudes in [1e150, 1.7e308]."""
    def big():
        return float(rng.choice([-1, 1]) * rng.uniform(1, 1.7) * 10.0 ** rng.integers(150, 308))

    d = {"body": {"position": [1.0, -2.0, 30.0], "rpy": [0.1, -0.05, 0.7],
                  "linear_velocity": [3.0, 1.0, 0.2], "angular_velocity": [0.1, 0.2, -0.3]},
         "gimbal": {"yaw": 0.3, "pitch": 0.5, "yaw_rate": 0.2, "pitch_rate": -0.1},
         "point": {"position": [20.0, 5.0, 0.0], "velocity": [0.0, 0.0, 0.0]}}
    for field in huge_fields:
        section, key = field.split(".")
        if field in SCALARS:
            d[section][key] = big()
        else:
            vec = list(d[section][key])
            for i in rng.choice(3, size=rng.integers(1, 4), replace=False):
                vec[i] = big()
            d[section][key] = vec
    return d


def _run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_velocity_never_prints_a_non_finite_number(tmp_path, capsys):
    rng = np.random.default_rng(11)
    path = tmp_path / "s.json"
    refused = passed = 0
    for case in range(60):
        fields = list(rng.choice(VECTORS + SCALARS, size=rng.integers(1, 4), replace=False))
        path.write_text(json.dumps(_state(rng, fields)))
        code, out, err = _run(["velocity", str(path), "--json"], capsys)
        tcode, tout, terr = _run(["velocity", str(path)], capsys)
        assert (code, err) == (tcode, terr), case  # text and JSON refuse alike
        if code == 0:
            passed += 1
            _strict_json(out)
            assert not NAN_TOKEN.search(tout), tout
            assert err == "" and terr == ""
            continue
        refused += 1
        assert code == 2 and out == "" and tout == "", (case, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in err, err
        named = lines[0].split("error: ", 1)[1].split(":", 1)[0]
        assert named in fields, (fields, lines[0])  # the input that caused it
        assert "overflowed" in lines[0] and "64-bit floats" in lines[0]
    assert refused > 10 and passed > 0, (refused, passed)  # the generator exercises both


def test_the_input_named_is_the_largest(tmp_path, capsys):
    path = tmp_path / "s.json"
    d = _state(np.random.default_rng(0), [])
    d["body"]["angular_velocity"] = [1e300, 0.0, 0.0]
    d["body"]["position"] = [1e250, 0.0, 0.0]
    path.write_text(json.dumps(d))
    code, out, err = _run(["velocity", str(path), "--json"], capsys)
    assert code == 2 and out == ""
    assert err.startswith("gimbalpin velocity: error: body.angular_velocity: expected values "
                          "small enough for the results to stay finite"), err
    assert "got [1e+300, 0.0, 0.0]" in err


def test_a_point_behind_the_camera_stays_a_documented_null(tmp_path, capsys):
    d = _state(np.random.default_rng(0), [])
    d["point"]["position"] = [-500.0, 0.0, 30.0]  # far behind: the camera looks ahead, down
    path = tmp_path / "s.json"
    path.write_text(json.dumps(d))
    code, out, err = _run(["velocity", str(path), "--json"], capsys)
    assert code == 0, err
    res = _strict_json(out)
    assert res["image"]["behind_camera"] is True and res["image"]["pixel"] is None


def test_view_writes_no_nan_into_the_page(tmp_path, capsys):
    rng = np.random.default_rng(3)
    for fields in (["body.linear_velocity"], ["point.position"], []):
        d = _state(rng, fields)
        path, html = tmp_path / "s.json", tmp_path / "v.html"
        path.write_text(json.dumps(d))
        code, out, err = _run(["view", str(path), "--html", str(html)], capsys)
        if not fields:
            assert code == 0 and html.is_file(), err
            continue
        assert code == 2 and not html.exists(), err
        assert len(err.strip().splitlines()) == 1 and fields[0] in err, err


def test_the_guard_itself_on_generated_results():
    rng = np.random.default_rng(8)
    for _ in range(200):
        result = {"a": {"b": rng.normal(size=(int(rng.integers(1, 4)), 3)).tolist(),
                        "c": float(rng.normal()), "d": None, "e": "text", "f": True},
                  "g": [rng.normal(size=3), (1, 2.5)], "h": 10 ** 400}
        assert first_non_finite(result) is None
        where = rng.integers(0, 3)
        bad = float(rng.choice([np.inf, -np.inf, np.nan]))
        if where == 0:
            result["a"]["b"][0][1] = bad
            path = "a.b[0][1]"
        elif where == 1:
            result["g"][0][2] = bad
            path = "g[0][2]"
        else:
            result["a"]["c"] = bad
            path = "a.c"
        found = first_non_finite(result)
        assert found is not None and found[0] == path
        inputs = {"small": [1.0, 2.0], "big": [3.0, -1e200], "none": None}
        assert largest_input(inputs)[0] == "big"
        with pytest.raises(gp.InvalidInputError, match=rf"^big: .*\({re.escape(path)} "
                                                        "overflowed"):
            ensure_finite(result, inputs)


def test_the_row_guard_skips_what_is_undefined_by_design():
    cols = {"u": np.array([1.0, np.nan, 2.0]), "w": np.array([0.0, 1.0, 2.0])}
    inputs = {"vx": np.array([1.0, 2.0, 1e300]), "vy": np.array([5.0, 7.0, 0.0])}
    label = "f.csv line {}".format
    ensure_finite_rows(cols, inputs, lambda k: label(k + 2),
                       undefined={"u": np.array([False, True, False])})
    with pytest.raises(gp.InvalidInputError, match=r"^f.csv line 3, column 'vy': .*\(u "
                                                   "overflowed to NaN"):
        ensure_finite_rows(cols, inputs, lambda k: label(k + 2))
    cols["w"][2] = np.inf
    with pytest.raises(gp.InvalidInputError, match=r"^f.csv line 4, column 'vx'.*got 1e\+300"):
        ensure_finite_rows(cols, inputs, lambda k: label(k + 2),
                           undefined={"u": np.array([False, True, False])})
