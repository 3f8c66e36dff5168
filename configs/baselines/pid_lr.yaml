# PID with load relief (agents/controllers/pid_lr.py); validated into
# agents.controllers.pid_lr.PIDLRConfig.  The PID gains and servo of pid.yaml, plus alpha
# feedback into the pitch error, e' = e + k_lr(s) alpha^, with the angle-of-attack estimate
# alpha^ = F_lr F (accel - c_delta(s) theta2) / c_alpha(s) from the lateral accelerometer and
# the nozzle angle (sensors entries 2 and 6).
#
# c_alpha, c_delta: the quasi-static lateral specific force at the IMU per rad of angle of
# attack and per rad of nozzle, from the rigid frozen-time linear model of FlexRocket-v0
# (flexrocket_env.linear.linear_model, paper_high_flex, physical model) at each breakpoint
# (t = s x 70 s; at burnout t = 69.9 s); the static condensation of the flexible model gives
# the same values within 0.3 % (tests/test_pid_lr.py).
#
# Why the design is what it is (FlexRocket-v1 flights, 100 dispersed episodes, seeds 0-99):
# * the peak bending_load_frac sits at mid-body (6.4 m, the station of the peak in most
#   episodes) at 32-47 s, around max-q, and is set by the nozzle, not by the air: over
#   15-55 s it fits |0.19 (q alpha / 1e4 Pa rad) - 35.7 theta2 / rad| (R^2 0.95), i.e. the thrust's
#   side force at the tail (trim theta2 ~ 0.23 x alpha) carries about 90 % of the peak load;
# * of the PID's mean peak load (0.519) the calm-air flight gives 0.27 (the pitch program's own
#   alpha, 1.5-2 deg at max-q), the sensor noise through kp and kd about 0.09 (0.433 without
#   noise) and the 1-cosine gust about 0.05 (0.470 without it);
# * the former relief (k_lr 0.6, F_lr at 0.4 Hz, the PID's 3 Hz torque-mode filter) had its
#   phase lag inside the gust band (2-4 s gusts, 0.25-0.5 Hz): when a gust opposed the wind,
#   the vehicle turned back towards the program just as the wind returned and the nozzle
#   swung 0.6 deg further than the PID's (seed 27: peak load 0.637 -> 0.942), so 49 of 100
#   dispersed episodes peaked higher and the mean peak load rose 1.7 %.
# Redesign: F_lr at 0.1 Hz (-21 dB at a 3 s gust: the relief acts on the pitch program's alpha
# and the quasi-steady wind only, and leaves the gust to the attitude loop), k_lr 0.45 around
# max-q (a slow estimate costs lower gain margin: 0.6 at 0.15 Hz leaves 5.5 dB at max-q), and the
# torque-mode bending filter at 2.5 Hz instead of 3 Hz (less attitude and gyro noise on the
# nozzle; mode 1 at -12.5 dB instead of -9.1 dB, upper gain margin 8.3 -> 7.0 dB; 2 Hz cuts
# the noise more but leaves 4.9 dB upper gain margin at burnout).
#
# k_lr (rad of attitude given way per rad of alpha): 0.45 over s = 0.4 .. 0.6 (max-q at
# 33.9 s), ramped in from s = 0.15 and out slowly to burnout.  Margins on the linear model with
# bending (agents.margins, loop broken at the nozzle command, flexrocket design rows pid_lr),
# 0.5 to 69.9 s: torque mode: lower GM >= 6.7 dB, upper >= 6.7 dB, PM >= 37.7 deg,
# mode 1 <= -11.1 dB; angle mode (8 Hz filter, unchanged): >= 6.4 dB, >= 10.8 dB,
# >= 36.3 deg, mode 1 <= -13.6 dB.
#
# FlexRocket-v1 (torque mode), 100 episodes per level, seeds 0-99, against the plain PID
# (mean over episodes of each episode's peak): the README table (eval-v1 block) has the
# figures; at design time: dispersed q alpha -8.3 %, bending_load_frac -7.1 %, pitch RMS
# 0.50 deg (PID 0.13 deg); severe q alpha -18.7 %, bending_load_frac -17.0 %, pitch RMS
# 0.54 deg (PID 0.20 deg); success 100 % at both (PID 99 %, 97 %).  The pitch RMS is the
# cost: the relief turns the vehicle off the pitch program by k_lr alpha^ (about 0.7 deg of
# the nominal alpha alone).
schedule_burn_fraction: [0, 0.15, 0.3, 0.5, 0.7, 0.85, 1]
kp: [1, 0.918, 0.831, 0.715, 0.6, 0.515, 0.434]
ki: [0.2, 0.184, 0.166, 0.143, 0.12, 0.103, 0.087]
kd: [0.6, 0.551, 0.498, 0.429, 0.36, 0.309, 0.26]
integrator_limit_deg: 2.0
load_relief_gain: 0.0
relief_burn_fraction: [0, 0.15, 0.3, 0.4, 0.5, 0.6, 0.7, 0.85, 1]
load_relief_schedule: [0, 0, 0.225, 0.45, 0.45, 0.45, 0.3, 0.15, 0]
alpha_accel_schedule: [0, -2.137, -7.85, -11.603, -13.608, -13.193, -10.679, -5.421, -1.686]
nozzle_accel_schedule: [20.29, 22.2, 24.51, 26.33, 28.45, 30.94, 33.9, 39.59, 47.69]
accel_filter_hz: 0.1
accel_filter_zeta: 0.7
filter_type: lowpass
filter_hz: 8.0
filter_zeta: 0.6
notch_depth: 0.1
filter_attitude: true
torque_mode_filter_hz: 2.5
torque_mode_filter_zeta: 0.5
servo_wn_radps: 40.0
servo_zeta: 1.0
