# The env's built-in `dispersed` level (flexrocket_env/envs/task.py) as explicit distributions,
# for the default task (wind_speed_mps 20, gust_speed_mps 10, gust_time_s 33, sensor_station
# 0.5) and a two-mode vehicle.  Loaded by `flexrocket montecarlo --dispersion dispersed`.
#
# base_level: the env's level underneath (what is not listed keeps that level's values).
# parameters: episode parameters (flexrocket_env.envs.task.EPISODE_PARAMETERS), each
#   a number (fixed), or {distribution: uniform, lo, hi} or
#   {distribution: normal, mean, sigma, lo (optional), hi (optional)} (truncated at lo/hi);
#   random_sign: true draws the magnitude, then the sign (+/- with probability 1/2).
# Draws per run, in the order listed, from the run's generator.
base_level: "off"
parameters:
  # wind: peak 1.5 x 20 m/s x U(0.5, 1) with random sign, at U(8, 14) km, width 4 km
  wind_peak_mps: {distribution: uniform, lo: 15.0, hi: 30.0, random_sign: true}
  wind_peak_height_m: {distribution: uniform, lo: 8000.0, hi: 14000.0}
  wind_width_m: 4000.0
  # gust: 1.5 x 10 m/s x U(0.5, 1), random sign, start 33 s + U(-3, 3) s, duration U(2, 4) s
  gust_amplitude_mps: {distribution: uniform, lo: 7.5, hi: 15.0, random_sign: true}
  gust_start_s: {distribution: uniform, lo: 30.0, hi: 36.0}
  gust_duration_s: {distribution: uniform, lo: 2.0, hi: 4.0}
  # sensor noise, 2 x nominal (1 sigma)
  gyro_noise_radps: 2.0e-3
  attitude_noise_rad: 2.0e-3
  accel_noise_mps2: 0.1
  # vehicle
  stiffness_factor: {distribution: uniform, lo: 0.85, hi: 1.15}
  modal_damping_add_1: {distribution: uniform, lo: 0.0, hi: 0.02}
  modal_damping_add_2: {distribution: uniform, lo: 0.0, hi: 0.02}
  mass_flow_factor: {distribution: uniform, lo: 0.98, hi: 1.02}
  isp_factor: {distribution: uniform, lo: 0.98, hi: 1.02}
  normal_force_factor: {distribution: uniform, lo: 0.85, hi: 1.15}
  axial_force_factor: {distribution: uniform, lo: 0.9, hi: 1.1}
  sensor_station: {distribution: uniform, lo: 0.47, hi: 0.53}
