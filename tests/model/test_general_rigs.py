"""Rigs the core did not ship: other stabilizer orders, rotated placements, camera mounts, extra
joints, a real third-party UAV. Each is checked against finite differences (1e-7) and, where the
note's geometry holds, against its closed form (1e-12)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.model.build import GimbalParams, attach_gimbal, build_rig
from gimbalpin.model.settings import RigSettings
from gimbalpin.model.urdf_io import warn_missing_meshes
from gimbalpin.routes import derivation
from gimbalpin.routes.check import (
    QUANTITIES,
    closed_form_route,
    finite_difference_route,
    pinocchio_route,
    run_check,
    sample_scenarios,
)
from rigs import edited_default, iris_urdf, rotated_stabilizer_rig

from conftest import TOL_EXACT, TOL_FD, assert_close


def built(**kw) -> gp.Rig:
    text, settings = build_rig(GimbalParams(**kw), name="built")
    return gp.Rig.from_urdf_string(text, settings=settings, source="built")


def assert_level_and_fd(rig, n=300, seed=5):
    """S level with vertical angular velocity, and every route within FD tolerance."""
    scenarios = sample_scenarios(rig, n, seed)
    for sc in scenarios[:100]:
        m = gp.camera_motion(rig, sc.state)
        assert_close(m.stabilizer.R_wf[:, 2], [0, 0, 1], 1e-13, "S level")
        assert_close(m.stabilizer.omega_f_w[:2], [0, 0], 1e-12, "S turns about the vertical")
    report = run_check(rig, scenarios)
    assert report.passed, report.format_table()
    return report


def test_pitch_then_roll_stabilizer():
    rig = built(stabilizer_order="pitch-roll")
    assert rig.stabilizer.order == "pitch-roll"
    report = assert_level_and_fd(rig)
    assert "closed_form" in report.skipped_routes and "adjoint" in report.routes
    # S is level and heads near the body's yaw (exactly only for roll-pitch)
    st = gp.State.from_rpy([0, 0, 0], [0.2, 0.3, 1.0])
    m = gp.camera_motion(rig, st)
    heading = math.atan2(m.stabilizer.R_wf[1, 0], m.stabilizer.R_wf[0, 0])
    assert abs(heading - 1.0) < 0.1


def test_pitch_then_roll_flip_is_a_singularity():
    rig = built(stabilizer_order="pitch-roll")
    with pytest.raises(gp.SingularityError, match="pitch-roll"):
        gp.camera_motion(rig, gp.State.from_rpy([0, 0, 0], [math.pi / 2, 0.4, 0.2]))
    gp.camera_motion(rig, gp.State.from_rpy([0, 0, 0], [math.radians(89.0), 0.4, 0.2]))


def test_rotated_placement_between_the_stabilizer_joints():
    rig = rotated_stabilizer_rig()
    report = assert_level_and_fd(rig)
    assert "closed_form" in report.skipped_routes


def test_camera_mount_offset_and_rotation_uses_the_extended_closed_form():
    rig = built(camera_offset=(0.035, -0.01, -0.02), camera_rpy=(0.1, 0.25, -0.15))
    geom = rig.note_geometry()
    assert_close(geom.t_gc, [0.035, -0.01, -0.02], 1e-15, "mount offset")
    report = assert_level_and_fd(rig)
    assert report.routes == ["pinocchio", "closed_form", "adjoint", "batch", "hotpath"]
    # and closed form vs Pinocchio within 1e-12 (the report's route rows say so; spelled out)
    for sc in sample_scenarios(rig, 200, seed=9):
        a = pinocchio_route(rig, sc.state, sc.p_i_w, sc.v_i_w)
        b = closed_form_route(rig, sc.state, sc.p_i_w, sc.v_i_w)
        for qty in QUANTITIES:
            assert_close(getattr(a, qty), getattr(b, qty), TOL_EXACT, qty)


def test_without_the_mount_term_the_closed_form_is_wrong():
    """The extension matters: the note's formula for G applied to C misses the mount.

    (A pure translation alone changes C_p_i but not C_pdot_i: two frames with the same axes on
    one body see a point move alike; the rotation changes both.)"""
    rig = built(camera_offset=(0.05, 0.0, -0.03), camera_rpy=(0.0, 0.3, 0.2))
    sc = sample_scenarios(rig, 1, seed=2)[0]
    g = rig.note_geometry()
    wrong = derivation.derive(sc.state, g.t_bs, sc.p_i_w, sc.v_i_w)  # mount ignored
    right = derivation.derive(sc.state, g, sc.p_i_w, sc.v_i_w)
    fd = finite_difference_route(rig, sc.state, sc.p_i_w, sc.v_i_w)
    assert_close(right.pdot_i_c, fd.pdot_i_c, TOL_FD, "with the mount")
    assert_close(right.p_i_c, fd.p_i_c, 1e-12, "position with the mount")
    assert np.max(np.abs(wrong.pdot_i_c - fd.pdot_i_c)) > 1e-3
    assert np.max(np.abs(wrong.p_i_c - fd.p_i_c)) > 1e-3


def test_parallel_or_non_spanning_stabilizer_axes_are_refused():
    parallel = edited_default('<axis xyz="0 1 0"/>\n    <limit lower="-3.141592653589793"',
                              '<axis xyz="1 0 0"/>\n    <limit lower="-3.141592653589793"')
    with pytest.raises(gp.RigError, match="parallel axes"):
        gp.Rig.from_urdf_string(parallel)
    vertical = edited_default('<axis xyz="0 1 0"/>\n    <limit lower="-3.141592653589793"',
                              '<axis xyz="0 0 1"/>\n    <limit lower="-3.141592653589793"')
    with pytest.raises(gp.RigError, match="do not span roll and pitch"):
        gp.Rig.from_urdf_string(vertical)


LANDING_GEAR = """
  <joint name="landing_gear" type="revolute">
    <parent link="base_link"/>
    <child link="gear_link"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <link name="gear_link"/>
  <joint name="sensor_mount" type="fixed">
    <parent link="base_link"/>
    <child link="lidar_link"/>
    <origin xyz="0.1 0 0.05" rpy="0 0 0"/>
  </joint>
  <link name="lidar_link"/>
</robot>"""


def test_extra_joints_are_held_and_never_move_the_camera(generic_state):
    text = gp.default_urdf_path().read_text().replace("</robot>", LANDING_GEAR)
    free = gp.Rig.from_urdf_string(text)
    held = gp.Rig.from_urdf_string(text, settings=RigSettings(held={"landing_gear": 0.8}))
    assert free.neutral[free.model.joints[free.model.getJointId("landing_gear")].idx_q] == 0.0
    a, b = gp.camera_motion(free, generic_state), gp.camera_motion(held, generic_state)
    assert_close(a.camera.twist_local, b.camera.twist_local, 1e-15, "camera twist")
    jid = held.model.getJointId("landing_gear")
    assert b.q[held.model.joints[jid].idx_q] == 0.8 and b.v[held.model.joints[jid].idx_v] == 0.0
    assert_level_and_fd(held, n=100)
    with pytest.raises(gp.MissingNameError, match="landing_gearr"):
        gp.Rig.from_urdf_string(text, settings=RigSettings(held={"landing_gearr": 0.1}))
    with pytest.raises(gp.RigError, match="cannot be held"):
        gp.Rig.from_urdf_string(text, settings=RigSettings(held={"gimbal_yaw": 0.1}))


# ------------------------------------------------------------------ the PX4 Iris
IRIS = iris_urdf()
needs_iris = pytest.mark.skipif(IRIS is None, reason="example-robot-data is not installed")


@pytest.fixture(scope="module")
def iris_rig(tmp_path_factory):
    text, settings = attach_gimbal(IRIS, "iris__base_link",
                                   GimbalParams(stabilizer_offset=(0.05, 0.0, -0.08)))
    out = tmp_path_factory.mktemp("iris")
    path = out / "iris_gimbal.urdf"
    path.write_text(text)
    assert settings.package_dirs  # the meshes stay behind in the package: attach says where
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rig = gp.Rig.from_urdf(path, settings=settings)
    assert not any(issubclass(w.category, gp.MissingMeshWarning) for w in caught)
    return rig


@needs_iris
def test_iris_loads_with_its_meshes_found_in_place():
    with warnings.catch_warnings():
        warnings.simplefilter("error", gp.MissingMeshWarning)
        warn_missing_meshes(IRIS.read_text(), IRIS.parent, str(IRIS))


@needs_iris
def test_iris_with_attached_gimbal_agrees_with_finite_differences(iris_rig):
    assert iris_rig.names["base_link"] == "iris__base_link"
    rotors = [n for n in iris_rig.model.names if "rotor" in n]
    assert len(rotors) == 4
    report = assert_level_and_fd(iris_rig, n=300)
    assert report.routes[:3] == ["pinocchio", "closed_form", "adjoint"]  # the note's geometry
    for sc in sample_scenarios(iris_rig, 200, seed=11):
        a = pinocchio_route(iris_rig, sc.state, sc.p_i_w, sc.v_i_w)
        f = finite_difference_route(iris_rig, sc.state, sc.p_i_w, sc.v_i_w)
        for qty in ("omega_c_w", "v_c_w", "pdot_i_c"):
            assert_close(getattr(a, qty), getattr(f, qty), TOL_FD, qty)


@needs_iris
def test_iris_rotor_angles_do_not_change_the_camera(iris_rig, generic_state):
    held = {n: 1.3 * k for k, n in enumerate(iris_rig.model.names) if "rotor" in n}
    share = str(IRIS.parents[4])  # package://example-robot-data/... resolves from here
    with warnings.catch_warnings():
        warnings.simplefilter("error", gp.MissingMeshWarning)
        other = gp.Rig.from_urdf(iris_rig.urdf_path, settings=RigSettings(
            names=iris_rig.settings.names, held=held, package_dirs=(share,)))
    a, b = gp.camera_motion(iris_rig, generic_state), gp.camera_motion(other, generic_state)
    assert_close(b.camera.twist_local, a.camera.twist_local, 1e-15, "twist")
    assert_close(b.camera.p_f_w, a.camera.p_f_w, 1e-15, "pose")
