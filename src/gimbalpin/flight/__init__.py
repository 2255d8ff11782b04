"""Flight data in and out: PX4 logs, time series CSV, MAVLink gimbal messages, plots."""
