# PID gains tuned by gradient descent (flexrocket tune): flexrocket tune --action-mode angle --episodes 16 --iterations 6 --lr 0.2 --out results/tune_angle
# cost -0.937886 -> -0.948858 over 32 window rows
schedule_burn_fraction:
- 0.0
- 0.15
- 0.3
- 0.5
- 0.7
- 0.85
- 1.0
kp:
- 1.0
- 0.918
- 2.258892
- 1.943572
- 1.630969
- 0.515
- 0.434
ki:
- 0.2
- 0.184
- 0.451235
- 0.388714
- 0.326194
- 0.103
- 0.087
kd:
- 0.6
- 0.551
- 1.253027
- 0.961775
- 0.744994
- 0.309
- 0.26
integrator_limit_deg: 2.0
load_relief_gain: 0.0
filter_type: lowpass
filter_hz: 8.0
filter_zeta: 0.6
notch_depth: 0.1
filter_attitude: true
torque_mode_filter_hz: 3.0
torque_mode_filter_zeta: 0.5
servo_wn_radps: 40.0
servo_zeta: 1.0
