"""How fast does a ground mark move in the camera frame while the drone turns and the gimbal pans?

Run:  python examples/point_velocity.py
"""

import numpy as np

import gimbalpin as gp
from gimbalpin.routes import derivation


def main() -> None:
    rig = gp.Rig.default()  # the bundled urdf/uav_gimbal.urdf, loaded once
    state = gp.State.from_rpy(
        position=[0.0, 0.0, 30.0],                  # W_p_B [m]
        rpy=np.radians([10.0, 5.0, 40.0]),          # roll, pitch, yaw [rad]
        linear_velocity=[6.0, 5.0, 0.5],            # W_v_B [m/s], world axes
        angular_velocity=[0.05, -0.02, 0.15],       # B_omega_B [rad/s], body axes (IMU)
        gimbal_yaw=np.radians(20.0), gimbal_pitch=np.radians(35.0),
        gimbal_yaw_rate=0.3, gimbal_pitch_rate=-0.1,
    )
    motion = gp.camera_motion(rig, state)           # Pinocchio: stabilizer solved, FK, twists
    marks = np.array([[20.0, 28.0, 0.0], [25.0, 30.0, 0.0], [18.0, 35.0, 0.0]])  # W_p_i [m]
    v_c = gp.point_velocity(motion, marks)          # (3, 3): C_pdot_i [m/s], camera_link axes
    v_o = gp.point_velocity(motion, marks, frame="optical")  # same, optical axes (z forward)

    hand = derivation.derive(state, rig.note_geometry(), marks)  # the note, eq. (1)-(18)
    print("camera twist in C [v; omega]:", np.round(motion.camera.twist_local, 4))
    for p, vc, vo in zip(marks, v_c, v_o, strict=True):
        print(f"mark {p}: C_pdot_i = {np.round(vc, 4)} m/s, O_pdot_i = {np.round(vo, 4)} m/s")
    print(f"max |Pinocchio - hand derivation| = {np.max(np.abs(v_c - hand.pdot_i_c)):.2e} m/s")


if __name__ == "__main__":
    main()
