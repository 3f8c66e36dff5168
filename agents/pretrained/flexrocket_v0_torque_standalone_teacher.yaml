# The teacher of the stand-alone autopilot (agents/pretrained/flexrocket_v0_torque_standalone.zip):
# the built-in pid (configs/baselines/pid.yaml, below unchanged) with its integral gains ki x 1.5,
# chosen on 32 dispersed torque-mode episodes of seeds 11,000,000-11,000,031 (ki x 1.5: pitch RMS
# 0.79 x the pid's at 1.00 x its mean peak root moment; kp x 1.2: 0.91 x, 1.02 x; kd x 1.2:
# 1.00 x, 1.00 x; ki x 2: 0.68 x, 1.00 x).  The student is the ARX least-squares fit of it.
# Torque-mode margins (agents.margins.pid_return_ratio at 8 frozen times over the burn): gain
# >= 8.2 dB lower, >= 8.2 dB upper, phase >= 41 deg, mode 1 <= -7.9 dB (the pid: 8.8, 8.2, 41, -7.9).
# Gain-scheduled PID pitch autopilot (agents/controllers/pid.py); validated into agents.controllers.pid.PIDConfig.
# Gains in rad of nozzle per rad of pitch error (kp), per rad s (ki), per rad/s (kd),
# scheduled over the burn fraction s = t / t_burn.  Design (scripts/design.py): a PD with a
# 4 rad/s crossover at lift-off, scaled by 1 / |M_delta(t)| (control moment per rad of nozzle,
# 7.05 -> 16.3 1/s^2 over the burn, from flexrocket_env.linear) so the crossover stays at
# ~4 rad/s; the integrator removes the pitch-program bias.  Margins (configs as here):
# angle mode >= 8.4 dB (lower, at max-q), >= 10.9 dB (upper), >= 36 deg, bending mode 1 at
# <= -13 dB (gain stabilised); torque mode >= 8.8 / 8.2 dB, >= 41 deg, mode 1 <= -7.9 dB.
schedule_burn_fraction: [0.0, 0.15, 0.3, 0.5, 0.7, 0.85, 1.0]
kp: [1.0, 0.918, 0.831, 0.715, 0.6, 0.515, 0.434]
ki: [0.3, 0.276, 0.249, 0.2145, 0.18, 0.1545, 0.1305]
kd: [0.6, 0.551, 0.498, 0.429, 0.36, 0.309, 0.26]
integrator_limit_deg: 2.0
# load-relief term on the lateral accelerometer, cmd += k a_f (rad per m/s^2); off: 0.005
# cuts max q alpha by ~3 % over 20 dispersed episodes but erodes the margins (phase margin
# 22 deg at burnout, mode 1 no longer gain-stabilised: the accelerometer sees the nozzle's
# inertial reaction and the bending), so the baseline flies without it
load_relief_gain: 0.0
# bending filter on the rate gyro: 2nd-order low-pass, Tustin at the control rate (its zeros
# at Nyquist also suppress mode 2, 18-26 Hz, which aliases near the 25 Hz Nyquist frequency)
filter_type: lowpass
filter_hz: 8.0
filter_zeta: 0.6
notch_depth: 0.1
filter_attitude: true        # the same filter on the attitude: halves the noise-driven gimbal rate
# torque mode: the free hinge and the sampled inner servo leave mode 1 lightly damped (about
# 1 %), so the filter is lower there to gain-stabilise it (design: scripts/design.py)
torque_mode_filter_hz: 3.0
torque_mode_filter_zeta: 0.5
# inner gimbal servo of the torque mode: tau = J2 wn^2 (cmd - th2) - 2 zeta J2 wn th2dot
# (wn = 40 rad/s: at 30 rad/s the sampled servo couples with mode 1 at ~27 rad/s and removes its
# damping; 2 zeta wn dt must stay well below 2 for the sampled loop to be stable)
servo_wn_radps: 40.0
servo_zeta: 1.0
