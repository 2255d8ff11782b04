"""What a new user's walkthrough found, kept fixed: rows named as the user finds them, the
states CSV's lock heading, a missing --compare file, extra hints, plain numbers in messages."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.flight.replay import evaluate_series
from gimbalpin.flight.series import STATE_COLUMNS, read_states_csv
from gimbalpin.inputs import describe
from gimbalpin.optional import EXTRAS
from rigs import mode_rig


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


def test_bench_compare_with_a_missing_or_foreign_file_is_an_error(tmp_path, capsys):
    assert main(["bench", "--quick", "--compare", str(tmp_path / "nothere.json")]) == 2
    assert "nothere.json" in capsys.readouterr().err
    (tmp_path / "x.json").write_text("[1, 2]")
    assert main(["bench", "--quick", "--compare", str(tmp_path / "x.json")]) == 2


def test_replay_names_the_gimbal_option_it_was_given(tmp_path, capsys):
    log = tmp_path / "log.ulg"
    log.write_bytes(b"not read: the option is checked first")
    code = main(["replay", str(log), "--point", "5", "5", "0", "--gimbal", "0.2,3",
                 "--out", str(tmp_path / "o.csv")])
    err = capsys.readouterr().err
    assert code == 2 and "--gimbal (pitch)" in err, err


def test_every_optional_package_names_its_own_extra():
    assert EXTRAS["pymavlink"][1] == "mavlink" and EXTRAS["numba"][1] == "fast"
    assert EXTRAS["mujoco"][1] == "bench" and EXTRAS["distributed"][1] == "dask"


def test_messages_show_plain_numbers_and_the_role():
    assert describe(np.float64("nan")) == "nan" and describe(np.int64(3)) == "3"
    text = gp.default_urdf_path().read_text()
    names = dict(gp.RigSettings().names, gimbal_pitch="tilt_joint")
    with pytest.raises(gp.MissingNameError, match=r"roles.gimbal_pitch"):
        gp.Rig.from_urdf_string(text, settings=gp.RigSettings(names=names))
    assert "BatchKinematics" not in gp.__all__ and "frame_twist" not in gp.__all__
