"""State files (``gimbalpin.scenario``) that must be refused, naming the field: a key given twice,
numbers beyond float range (integers too large for a float included), booleans, strings and nulls
where numbers belong, a missing gimbal angle where the file gives the gimbal's state; rates and
velocities keep their default. Every class is generated (seeded) over every field it applies
to."""

from __future__ import annotations

import json

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.io.reading import parse_json
from gimbalpin.scenario import Scenario, load_scenario

BASE = {"body": {"position": [0.0, 0.0, 30.0], "rpy": [0.1, 0.05, 0.7],
                 "linear_velocity": [6.0, 5.0, 0.5], "angular_velocity": [0.05, -0.02, 0.15]},
        "gimbal": {"yaw": 0.35, "pitch": 0.61, "yaw_rate": 0.3, "pitch_rate": -0.1},
        "point": {"position": [20.0, 28.0, 0.0], "velocity": [0.0, 0.0, 0.0]}}


#: every numeric field of a state file: (section, key, length or None for a scalar)
FIELDS = [("body", "position", 3), ("body", "rpy", 3), ("body", "linear_velocity", 3),
          ("body", "angular_velocity", 3), ("gimbal", "yaw", None), ("gimbal", "pitch", None),
          ("gimbal", "yaw_rate", None), ("gimbal", "pitch_rate", None),
          ("point", "position", 3), ("point", "velocity", 3)]


def _text(d):
    return json.dumps(d)


def _with_duplicate(rng):
    """The base state file as text with one key repeated, and the dotted field it names."""
    objects = [("", BASE), ("body", BASE["body"]), ("gimbal", BASE["gimbal"]),
               ("point", BASE["point"])]
    where, obj = objects[int(rng.integers(len(objects)))]
    key = str(rng.choice(sorted(obj)))
    n = int(rng.integers(2, 4))

    def dump(path, value):
        if not isinstance(value, dict):
            return json.dumps(value)
        items = [f"{json.dumps(k)}: {dump(f'{path}.{k}' if path else k, v)}"
                 for k, v in value.items()]
        if path == where:
            extra = dump(f"{path}.{key}" if path else key, value[key])
            items += [f"{json.dumps(key)}: {extra}"] * (n - 1)
            rng.shuffle(items)
        return "{" + ", ".join(items) + "}"

    return dump("", BASE), (f"{where}.{key}" if where else key), n


def test_a_key_given_twice_is_refused_naming_the_field(tmp_path):
    rng = np.random.default_rng(1)
    path = tmp_path / "s.json"
    for _ in range(40):
        text, field, n = _with_duplicate(rng)
        path.write_text(text)
        with pytest.raises(gp.InvalidInputError) as info:
            load_scenario(path)
        assert info.value.field == field, text
        assert f"the key given {n} times" in str(info.value)
    deep = '{"a": [{"b": {"c": 1, "c": 2}}]}'
    with pytest.raises(gp.InvalidInputError, match=r"^a\[0\]\.b\.c: expected each key once"):
        parse_json(deep, "f.json", "a thing")


def _replace(field, value):
    d = json.loads(json.dumps(BASE))
    section, key, n = field
    if n is None or not isinstance(value, tuple):
        d[section][key] = value
    else:
        vec = list(d[section][key])
        vec[value[0]] = value[1]
        d[section][key] = vec
    return d


BAD_LEAVES = [(True, "a boolean"), (False, "a boolean"), ("1.5", "a string"),
              ("0", "a string"), (None, "None"), ({"x": 1}, "{'x': 1}"), ([1.0], None)]


def test_every_field_refuses_booleans_strings_and_nulls(tmp_path):
    rng = np.random.default_rng(2)
    path = tmp_path / "s.json"
    for field in FIELDS:
        section, key, n = field
        for leaf, what in BAD_LEAVES:
            if n is not None and rng.random() < 0.7:  # inside the vector
                value = (int(rng.integers(n)), leaf)
            else:
                value = leaf
            if n is not None and value == [1.0]:
                continue  # a 1-vector where 3 belong: a shape error, covered elsewhere
            path.write_text(_text(_replace(field, value)))
            with pytest.raises(gp.InvalidInputError) as info:
                load_scenario(path)
            assert info.value.field == f"{section}.{key}", (field, value, info.value)
            if what is not None and not isinstance(value, tuple) or what in ("a boolean",
                                                                             "a string"):
                assert what in str(info.value), (field, value, str(info.value))


def test_numbers_beyond_float_range_are_refused_naming_the_field(tmp_path):
    rng = np.random.default_rng(3)
    path = tmp_path / "s.json"
    for field in FIELDS:
        section, key, n = field
        for _ in range(3):
            digits = int(rng.choice([310, 400, 401, 2000, 5000, 20000]))  # 10^309 and up
            literal = ("-" if rng.random() < 0.5 else "") + (
                "1" + "0" * (digits - 1) if rng.random() < 0.5 else f"1e{digits}")
            d = _replace(field, 12345.0 if n is None else (int(rng.integers(n)), 12345.0))
            text = _text(d).replace("12345.0", literal, 1)
            path.write_text(text)
            with pytest.raises(gp.InvalidInputError) as info:
                load_scenario(path)
            assert info.value.field == f"{section}.{key}", (literal[:20], info.value)
            assert "within float range" in str(info.value), str(info.value)
    # a large but representable integer is a number
    d = _replace(("body", "position", 3), (0, 10 ** 300))
    path.write_text(_text(d))
    assert load_scenario(path).state.p_b_w[0] == 1e300


@pytest.mark.parametrize("missing", [("yaw",), ("pitch",), ("yaw", "pitch"), "section"])
def test_the_gimbal_angles_are_required_where_the_file_gives_the_gimbal(tmp_path, capsys,
                                                                        missing):
    d = json.loads(json.dumps(BASE))
    if missing == "section":
        del d["gimbal"]
        missing = ("yaw", "pitch")
    else:
        for k in missing:
            del d["gimbal"][k]
    path = tmp_path / "s.json"
    path.write_text(_text(d))
    first = f"gimbal.{missing[0]}"
    with pytest.raises(gp.InvalidInputError, match=f"^{first}: expected the gimbal's actual "
                                                   "angle"):
        load_scenario(path, require_gimbal=True)
    with pytest.raises(gp.InvalidInputError, match=f"^{first}"):
        Scenario.from_dict(d, require_gimbal=True)
    sc = load_scenario(path)  # a command that computes the angles may do without them
    for k in missing:
        assert getattr(sc.state, f"gimbal_{k}") == 0.0
    for command in (["velocity", str(path)], ["view", str(path), "--html",
                                               str(tmp_path / "v.html")]):
        assert main(command) == 2
        out, err = capsys.readouterr()
        assert err.startswith(f"gimbalpin {command[0]}: error: {first}: ") and out == ""
        assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "v.html").exists()


def test_rates_and_velocities_keep_their_default(tmp_path):
    d = json.loads(json.dumps(BASE))
    del d["gimbal"]["yaw_rate"], d["gimbal"]["pitch_rate"], d["point"]["velocity"]
    del d["body"]["linear_velocity"], d["body"]["angular_velocity"]
    path = tmp_path / "s.json"
    path.write_text(_text(d))
    sc = load_scenario(path, require_gimbal=True)
    assert sc.state.gimbal_yaw == 0.35 and sc.state.gimbal_yaw_rate == 0.0
    assert not sc.state.v_b_w.any() and not sc.v_i_w.any()
