"""A log whose content is wrong is refused with the file, the topic and the sample's time; a
repair the README promises is said once per log.

Logs are written with pyulog from a real log's formats (a slow climb, 2 s at 50 Hz), then one
class of damage is applied at a generated (seeded) sample: attitude quaternions all zero, or
one zero, one NaN, one off unit norm by far; a NaN position, velocity or rate; a timestamp
that goes back or repeats, in each topic. Through the library (an InputFileError naming the
topic and the time) and the command line (a child under a memory cap: one line, exit 2, the log
byte-identical, nothing written). Quaternions off unit norm by a little replay, with one
RepairedLogWarning saying how far off."""

from __future__ import annotations

import re
import struct
import warnings
import zlib

import numpy as np
import pytest

import gimbalpin as gp
from capped import one_line_refusal, run, snapshot
from gimbalpin.flight.replay import read_px4_log
from px4_data import LOGS, needs_logs

pyulog = pytest.importorskip("pyulog")
pytestmark = needs_logs

TOPICS = ("vehicle_attitude", "vehicle_angular_velocity", "vehicle_local_position")
N = 100


def _write(path, damage=None):
    """A clean log (every flag valid), then ``damage(data_by_topic)`` applied, written.

    A damage may return {marker: value}: each marker (a uint64 it put into a timestamp) is
    then replaced by ``value`` in the file's bytes; pyulog's writer orders messages by time,
    so a time that goes back can only be made after it has written them.
    """
    u = pyulog.ULog(str(LOGS[-1]), list(TOPICS))
    t_us = (1_000_000 + np.arange(N) * 20_000).astype(np.uint64)
    data = {}
    for d in u.data_list:
        for k in list(d.data):
            d.data[k] = np.zeros(N, dtype=d.data[k].dtype)
        d.data["timestamp"] = t_us.copy()
        if d.name == "vehicle_attitude":
            d.data["q[0]"][:] = 1
        if d.name == "vehicle_local_position":
            d.data["z"][:] = -10.0
            for k in d.data:
                if k.endswith("_valid"):
                    d.data[k][:] = 1
        data[d.name] = d.data
    patches = damage(data) if damage is not None else None
    u.write_ulog(str(path))
    if patches:
        raw = path.read_bytes()
        for marker, value in patches.items():
            old = struct.pack("<Q", marker)
            assert raw.count(old) == 1, marker
            raw = raw.replace(old, struct.pack("<Q", value))
        path.write_bytes(raw)


def _zero_all(data, k):
    for i in range(4):
        data["vehicle_attitude"][f"q[{i}]"][:] = 0


def _zero_one(data, k):
    for i in range(4):
        data["vehicle_attitude"][f"q[{i}]"][k] = 0


def _nan_q(data, k):
    data["vehicle_attitude"][f"q[{k % 4}]"][k] = np.nan


def _far_off(data, k):
    data["vehicle_attitude"]["q[0]"][k] = 0.5


def _nan_field(topic, field):
    def damage(data, k):
        data[topic][field][k] = np.nan
    return damage


def _time(topic, how):
    def damage(data, k):
        t = data[topic]["timestamp"]
        marker = int(t[k]) + 7 + TOPICS.index(topic)  # unique, in order: patched after writing
        t[k] = marker
        return {marker: int(t[k - 1]) if how == "repeats" else int(t[k - 1]) - 5_000}
    return damage


DAMAGES = {
    "all quaternions zero": (_zero_all, "vehicle_attitude", r"has norm 0, not 1"),
    "one quaternion zero": (_zero_one, "vehicle_attitude", r"has norm 0, not 1"),
    "a NaN quaternion": (_nan_q, "vehicle_attitude", r"is not finite"),
    "a quaternion far off unit norm": (_far_off, "vehicle_attitude", r"has norm 0\.5, not 1"),
    "a NaN position": (_nan_field("vehicle_local_position", "x"), "vehicle_local_position",
                       r"x is nan"),
    "a NaN velocity": (_nan_field("vehicle_local_position", "vz"), "vehicle_local_position",
                       r"vz is nan"),
    "a NaN rate": (_nan_field("vehicle_angular_velocity", "xyz[1]"), "vehicle_angular_velocity",
                   r"xyz\[1\] is nan"),
}
for _topic in TOPICS:
    DAMAGES[f"{_topic} time goes back"] = (_time(_topic, "back"), _topic, "goes back to")
    DAMAGES[f"{_topic} time repeats"] = (_time(_topic, "repeats"), _topic, "repeats")


@pytest.mark.parametrize("name", list(DAMAGES))
def test_damaged_logs_are_refused_naming_the_topic_and_the_time(tmp_path, name):
    damage, topic, needle = DAMAGES[name]
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    k = int(rng.integers(5, N - 5))
    path = tmp_path / "d.ulg"
    _write(path, lambda data: damage(data, k))
    t_k = (1_000_000 + k * 20_000) * 1e-6
    with pytest.raises(gp.InputFileError) as info:
        read_px4_log(path, rate=float(rng.choice([20.0, 50.0, 77.0])))
    msg = str(info.value)
    assert msg.startswith(f"{path}: {topic}"), msg
    assert re.search(needle, msg), msg
    if "time" not in name:
        assert f"t = {t_k:.6f} s (sample {k})" in msg or name == "all quaternions zero", msg
    else:
        assert f"sample {k}:" in msg, msg
    assert "body.rotation" not in msg
    out = tmp_path / "o.csv"
    before = snapshot(tmp_path)
    r = run(["replay", str(path), "--point", "5", "0", "0", "--out", str(out)], cwd=tmp_path)
    assert one_line_refusal(r, topic) is None, r.stderr
    assert snapshot(tmp_path) == before


def test_a_bad_sample_the_replay_does_not_use_is_no_error(tmp_path):
    def damage(data):  # the position topic starts later: attitude samples before it are unused
        data["vehicle_local_position"]["timestamp"] += np.uint64(200_000)
        data["vehicle_attitude"]["q[0]"][0] = np.nan
    path = tmp_path / "d.ulg"
    _write(path, damage)
    series = read_px4_log(path, rate=50.0)
    assert np.isfinite(series.states.R_wb).all()


def test_quaternions_a_little_off_unit_norm_are_normalised_and_said_once(tmp_path, capsys):
    rng = np.random.default_rng(4)
    scales = 1.0 + rng.uniform(-0.009, 0.009, N)
    scales[rng.random(N) < 0.5] = 1.0

    def damage(data):
        data["vehicle_attitude"]["q[0]"][:] = scales
    path = tmp_path / "d.ulg"
    _write(path, damage)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        series = read_px4_log(path, rate=50.0)
    repaired = [w for w in seen if issubclass(w.category, gp.errors.RepairedLogWarning)]
    assert len(repaired) == 1, [str(w.message) for w in seen]
    off = float(np.max(np.abs(scales.astype(np.float32).astype(float) - 1.0)))
    assert f"off unit norm by up to {off:.3g}" in str(repaired[0].message)
    _write(tmp_path / "clean.ulg")
    clean = read_px4_log(tmp_path / "clean.ulg", rate=50.0)
    assert np.allclose(series.states.R_wb, clean.states.R_wb, atol=1e-12)  # normalised
    r = run(["replay", str(path), "--point", "5", "0", "0", "--out", str(tmp_path / "o.csv")],
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "warning:" in lines[0] and "normalised" in lines[0], r.stderr


def test_round_off_is_not_a_repair(tmp_path):
    def damage(data):
        data["vehicle_attitude"]["q[0]"][:] = np.float32(1.0) + np.float32(1e-7)
    path = tmp_path / "d.ulg"
    _write(path, damage)
    with warnings.catch_warnings():
        warnings.simplefilter("error", gp.errors.RepairedLogWarning)
        read_px4_log(path, rate=50.0)


@pytest.mark.parametrize("log", LOGS, ids=[p.name for p in LOGS])
def test_the_shared_logs_pass_without_a_word(log):
    with warnings.catch_warnings():
        warnings.simplefilter("error", gp.errors.RepairedLogWarning)
        read_px4_log(log, rate=50.0, allow_invalid=True)
