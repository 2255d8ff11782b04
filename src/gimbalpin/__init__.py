"""gimbalpin: kinematics of a camera on a stabilized 2-axis gimbal carried by a UAV."""
