# PID with load relief (agents/controllers/pid_lr.py); validated into
# agents.controllers.pid_lr.PIDLRConfig.  The PID gains, filter and servo of pid.yaml, plus a
# load-relief gain on the filtered lateral accelerometer scheduled over the burn fraction:
# peak 0.005 rad per m/s^2 at s = 0.5 (t = 35 s, max-q at 33.9 s), 0.0015 at s = 0.3 and 0.7,
# zero elsewhere.  Larger peaks (0.01) cut q alpha further but the accelerometer also sees the
# bending and the nozzle's inertial reaction, and the station loads rise (FlexRocket-v1,
# 20 dispersed episodes: 25 % end on the bending limit at 0.01).
schedule_burn_fraction: [0.0, 0.15, 0.3, 0.5, 0.7, 0.85, 1.0]
kp: [1.0, 0.918, 0.831, 0.715, 0.6, 0.515, 0.434]
ki: [0.2, 0.184, 0.166, 0.143, 0.12, 0.103, 0.087]
kd: [0.6, 0.551, 0.498, 0.429, 0.36, 0.309, 0.26]
integrator_limit_deg: 2.0
load_relief_gain: 0.0
load_relief_schedule: [0.0, 0.0, 0.0015, 0.005, 0.0015, 0.0, 0.0]
accel_filter_hz: 1.0
accel_filter_zeta: 0.7
filter_type: lowpass
filter_hz: 8.0
filter_zeta: 0.6
notch_depth: 0.1
filter_attitude: true
torque_mode_filter_hz: 3.0
torque_mode_filter_zeta: 0.5
servo_wn_radps: 40.0
servo_zeta: 1.0
