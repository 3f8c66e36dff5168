# Gain-scheduled discrete LQR (agents/controllers/lqr.py); validated into agents.controllers.lqr.LQRConfig.
# Needs observation_mode="full_state".  Weights by Bryson's rule: Q_ii = 1 / max_i^2,
# R = 1 / max_nozzle^2 (angles in deg here, converted to rad).
schedule_times_s: [0.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0]
bending_modes: 1            # modes kept in the design model (mode 1 is fed back: actively damped)
max_pitch_error_deg: 1.0
max_pitch_integral_deg_s: 2.0
max_pitch_rate_degps: 2.0
max_lateral_velocity_mps: 50.0
max_modal_deflection_m: 0.05
max_modal_rate_mps: 1.0
max_nozzle_deg: 0.5
integrator_limit_deg_s: 5.0
servo_wn_radps: 40.0        # inner servo of the torque mode (as the PID; see pid.yaml)
servo_zeta: 1.0
