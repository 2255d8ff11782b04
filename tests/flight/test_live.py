"""Live MAVLink (gimbalpin.flight.live) against a simulated autopilot over loopback UDP.

Every command the autopilot receives equals, to float32, the command ``track`` computes for the
state it was sent for (that state rebuilt from the autopilot's own float32 fields another way:
pin.rpy, the axes swapped by hand); heartbeats arrive at 1 Hz; a stale stream stops the
commands, said, and they resume with the attitude.
"""

from __future__ import annotations

import threading

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.flight.live import is_connection, open_link, run_live
from gimbalpin.flight.live_state import LiveState
from gimbalpin.flight.series import FlightSeries
from gimbalpin.flight.track import track_flight
from mavlink_sim import BOOT0_MS, Autopilot, free_udp_port

pytest.importorskip("pymavlink")

TARGET = [0.0, 0.0, 0.0]  # the circle's centre on the ground


def _state(f):
    """The state of the autopilot's fields (NED/FRD float32), converted by hand."""
    roll, pitch, yaw = f["rpy"]
    R = pin.rpy.rpyToMatrix(roll, -pitch, np.pi / 2 - yaw)
    p, v, w = f["p"], f["v"], f["w"]
    return gp.State(np.array([p[1], p[0], -p[2]]), R, np.array([v[1], v[0], -v[2]]),
                    np.array([w[0], -w[1], -w[2]]))


def test_is_connection():
    for text in ("udpin:0.0.0.0:14550", "udpout:10.0.0.2:14550", "tcp:127.0.0.1:5760",
                 "tcpin:0.0.0.0:5760", "/dev/ttyUSB0", "/dev/serial/by-id/x", "COM3"):
        assert is_connection(text), text
    for text in ("flight.tlog", "log171.bin", "udp.csv", "/data/dev/ttyUSB0.ulg", "COMX"):
        assert not is_connection(text), text


def test_commands_equal_tracks_heartbeat_and_a_stale_stream(rig):
    port = free_udp_port()
    link = open_link(f"udpin:127.0.0.1:{port}", 255, 190)
    sim = Autopilot(port, 3.3, pause=(1.2, 2.2), other_system=7)
    said: list[str] = []
    stop = threading.Event()
    sim.start()
    try:
        out = run_live(rig, link, TARGET, command_rate=10.0, stale=0.4, duration=3.6,
                       stop=stop, say=said.append, record=True)
    finally:
        sim.stop.set()
        sim.join(5.0)
        link.close()
    assert sim.error is None and not sim.is_alive()
    cmds = sim.of_type("GIMBAL_MANAGER_SET_ATTITUDE")
    assert 15 <= len(cmds) == out.commands == len(out.sent), (len(cmds), out)
    # each command as received: the one recorded for its state, to float32
    for (_, msg), (_, _, cmd) in zip(cmds, out.sent, strict=True):
        assert (msg.target_system, msg.target_component, msg.gimbal_device_id) == (1, 1, 0)
        assert msg.get_srcSystem() == 255 and msg.get_srcComponent() == 190
        assert msg.flags == cmd.flags == 44
        np.testing.assert_allclose(msg.q, cmd.q, atol=1e-7)
        np.testing.assert_allclose([msg.angular_velocity_x, msg.angular_velocity_y,
                                    msg.angular_velocity_z], cmd.angular_velocity,
                                   rtol=1e-6, atol=1e-7)
    # ... and the state each was sent for is the autopilot's, and its command track's
    times = [t for t, _, _ in out.sent]
    truth = [_state(sim.sent[int(round(t * 1e3))]) for t in times]
    for (_, st, _), tr in zip(out.sent, truth, strict=True):
        np.testing.assert_allclose(st.R_wb, tr.R_wb, atol=1e-9)
        np.testing.assert_allclose(st.p_b_w, tr.p_b_w, atol=1e-9)
        np.testing.assert_allclose(st.v_b_w, tr.v_b_w, atol=1e-9)
        np.testing.assert_allclose(st.omega_b_b, tr.omega_b_b, atol=1e-9)
    t = np.array(times) - times[0]
    series = FlightSeries(t, gp.StateBatch.from_states(truth))
    track = track_flight(rig, series, TARGET, command_rate=1e6)  # every sample a command
    assert len(track.commands) == len(t)
    for (_, msg), ref in zip(cmds, track.mavlink_commands("vehicle"), strict=True):
        np.testing.assert_allclose(msg.q, ref.q, atol=1e-6)
        np.testing.assert_allclose([msg.angular_velocity_x, msg.angular_velocity_y,
                                    msg.angular_velocity_z], ref.angular_velocity, atol=1e-6)
    # heartbeats at 1 Hz (the first ones go before the autopilot is heard: udpin answers the
    # address it last heard)
    beats = [t for t, m in sim.of_type("HEARTBEAT") if m.get_srcSystem() == 255]
    assert len(beats) >= 2 and np.all(np.abs(np.diff(beats) - 1.0) < 0.15), beats
    # the stale stream: said, no command while it lasts, then again
    start = sim.started_at
    gap = [tr - start for tr, _ in cmds if 1.2 + 0.4 + 0.1 < tr - start < 2.2]
    assert gap == [], gap
    assert any(tr - start > 2.25 for tr, _ in cmds)
    assert any("the stream is stale: no attitude from system 1" in s for s in said), said
    assert any("attitude again from system 1" in s for s in said), said
    assert any("system 7 sends its attitude too: ignored" in s for s in said), said
    assert "positions from LOCAL_POSITION_NED about GPS_GLOBAL_ORIGIN (-35.3632621 deg, " \
        "149.1652374 deg, 584.000 m AMSL): --target is east, north, up of it [m]" in said, said
    assert out.stale == 1 and out.system == 1 and out.heartbeats >= 3
    assert out.position == "LOCAL_POSITION_NED"
    assert out.origin == pytest.approx((-35.3632621, 149.1652374, 584.0))
    assert 100 < out.states <= len(sim.sent) and min(times) * 1e3 >= BOOT0_MS


def _decoded(make):
    from pymavlink.dialects.v20 import ardupilotmega

    mav = ardupilotmega.MAVLink(None, srcSystem=1, srcComponent=1)
    return ardupilotmega.MAVLink(None).decode(bytearray(make(mav).pack(mav)))


def test_live_state_local_position_about_its_origin_and_late_packets_dropped():
    said: list[str] = []
    live = LiveState(None, 60.0, said.append)
    live.feed(_decoded(lambda m: m.global_position_int_encode(1000, -353632621, 1491652374,
                                                              584000, 0, 0, 0, 0, 0)))
    live.feed(_decoded(lambda m: m.local_position_ned_encode(1000, 1.0, 2.0, -3.0, 0.5, 0, 0)))
    assert live.position is None  # no attitude yet: the system not known
    live.feed(_decoded(lambda m: m.attitude_encode(1000, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)))
    live.feed(_decoded(lambda m: m.global_position_int_encode(1000, -353632621, 1491652374,
                                                              584000, 0, 0, 0, 0, 0)))
    live.feed(_decoded(lambda m: m.gps_global_origin_encode(-353632621, 1491652374, 584000, 0)))
    live.feed(_decoded(lambda m: m.local_position_ned_encode(1000, 1.0, 2.0, -3.0, 0.5, 0, 0)))
    assert live.origin == pytest.approx((-35.3632621, 149.1652374, 584.0))  # at once
    live.feed(_decoded(lambda m: m.attitude_encode(1100, 0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0)))
    assert live.position == "LOCAL_POSITION_NED" and live.states == 1
    t, st = live.latest
    assert t == pytest.approx(1.1)
    np.testing.assert_allclose(st.p_b_w, [2.0, 1.0 + 0.5 * 0.1, 3.0], atol=1e-7)  # v dt
    np.testing.assert_allclose(st.R_wb[:, 0], [1.0, 0.0, 0.0], atol=1e-7)  # yaw 90: east
    live.feed(_decoded(lambda m: m.attitude_encode(1050, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)))
    assert live.states == 1  # late: dropped
    live.feed(_decoded(lambda m: m.attitude_quaternion_encode(1200, 2.0, 0, 0, 0, 0, 0, 0)))
    assert live.states == 1 and live.refused == 1 and "quaternion of norm 2" in said[-1]


def test_without_the_local_origin_global_position_about_home():
    import time

    live = LiveState(None, 0.01, lambda m: None)
    live.feed(_decoded(lambda m: m.attitude_encode(900, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)))
    live.feed(_decoded(lambda m: m.home_position_encode(-353632621, 1491652374, 584000, 0, 0, 0,
                                                        [1, 0, 0, 0], 0, 0, 0)))
    glob = _decoded(lambda m: m.global_position_int_encode(1000, -353632621, 1491652374 + 100,
                                                           594000, 10000, 100, 0, -50, 0))
    live.feed(glob)
    live.feed(_decoded(lambda m: m.local_position_ned_encode(1000, 1.0, 2.0, -3.0, 0.5, 0, 0)))
    assert live.position is None  # a GPS_GLOBAL_ORIGIN may still come
    time.sleep(0.02)
    live.feed(glob)
    live.feed(_decoded(lambda m: m.attitude_encode(1000, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)))
    assert live.position == "GLOBAL_POSITION_INT" and live.origin == pytest.approx(
        (-35.3632621, 149.1652374, 584.0))
    _, st = live.latest
    east = np.radians(1e-5) * 6378137.0 * np.cos(np.radians(35.3632621))  # 1e-5 deg of lon
    np.testing.assert_allclose(st.p_b_w, [east, 0.0, 10.0], atol=2e-3)
    np.testing.assert_allclose(st.v_b_w, [0.0, 1.0, 0.5], atol=1e-12)  # NED cm/s -> ENU m/s


class _Unplugged:
    def write(self, packet):
        raise OSError(5, "Input/output error")

    def recv_match(self, blocking=False, timeout=None):
        return None


def test_a_failed_link_ends_the_run_saying_why(rig):
    said: list[str] = []
    out = run_live(rig, _Unplugged(), TARGET, duration=5.0, say=said.append)
    assert out.error == "the link failed ([Errno 5] Input/output error)" and said == [out.error]
    assert out.seconds < 1.0 and out.commands == 0


def test_live_commands_of_a_3_axis_head_equal_its_track():
    """A 3-axis head live: each command as received equals the track's for the same state."""
    from head3_rigs import bundled

    rig = bundled()
    port = free_udp_port()
    link = open_link(f"udpin:127.0.0.1:{port}", 255, 190)
    sim = Autopilot(port, 2.0)
    sim.start()
    try:
        out = run_live(rig, link, TARGET, command_rate=10.0, stale=0.4, duration=1.8,
                       stop=threading.Event(), say=lambda s: None, record=True)
    finally:
        sim.stop.set()
        sim.join(5.0)
        link.close()
    assert sim.error is None
    cmds = sim.of_type("GIMBAL_MANAGER_SET_ATTITUDE")
    assert 8 <= len(cmds) == out.commands == len(out.sent)
    times = [t for t, _, _ in out.sent]
    series = FlightSeries(np.array(times) - times[0],
                          gp.StateBatch.from_states([st for _, st, _ in out.sent]))
    track = track_flight(rig, series, TARGET, command_rate=1e6)
    for (_, msg), ref in zip(cmds, track.mavlink_commands("vehicle"), strict=True):
        np.testing.assert_allclose(msg.q, ref.q, atol=1e-6)
        np.testing.assert_allclose([msg.angular_velocity_x, msg.angular_velocity_y,
                                    msg.angular_velocity_z], ref.angular_velocity, atol=1e-6)
