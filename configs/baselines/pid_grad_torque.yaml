# PID gains tuned by gradient descent (flexrocket tune): flexrocket tune --action-mode torque --episodes 16 --iterations 6 --lr 0.2 --out results/tune_torque
# cost -0.938540 -> -0.948845 over 32 window rows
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
- 2.014367
- 1.793339
- 1.506393
- 0.515
- 0.434
ki:
- 0.2
- 0.184
- 0.415748
- 0.363205
- 0.304757
- 0.103
- 0.087
kd:
- 0.6
- 0.551
- 1.139713
- 0.920507
- 0.737421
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
