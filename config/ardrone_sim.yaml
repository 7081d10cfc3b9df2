# vif: the simulated AR.Drone rig (the paper's platform). These are exactly the
# built-in defaults (vif::Config{}); every key may be left out.
# Units: SI (m, s, rad) unless the key says otherwise (_deg, _px, _hz).

imu:                              # 200 Hz, ADIS16448-like noise
  rate_hz: 200
  gyro_noise_density: 2.0e-4      # rad/s/sqrt(Hz)
  gyro_random_walk: 2.0e-5        # rad/s^2/sqrt(Hz)
  accel_noise_density: 2.0e-3     # m/s^2/sqrt(Hz)
  accel_random_walk: 3.0e-3       # m/s^3/sqrt(Hz)
  q_B_I: [1, 0, 0, 0]             # IMU frame = thrust-aligned body frame (w, x, y, z)
  max_gap_s: 0.02                 # a longer pause between samples is reported as an IMU gap
  max_bridged_gap_s: 1.0          # a longer gap is not bridged: the run ends there

camera:                           # front camera, 320x240 at 7 Hz, ~93 deg horizontal field of view
  intrinsics:
    width: 320
    height: 240
    fx: 156.7                     # tan(46.5 deg) = 1.0538 distorts to 1.0213 = 160 / 156.7
    fy: 156.7
    cx: 159.5
    cy: 119.5
    distortion: radtan            # none | radtan (k1 k2 p1 p2) | equidistant (k1 k2 k3 k4)
    coefficients: [-0.03, 0.002, 0, 0]
  rate_hz: 7
  # camera axes in the body frame: z_C = x_B (looks forward), x_C = -y_B, y_C = -z_B
  R_B_C: [ 0,  0, 1,
          -1,  0, 0,
           0, -1, 0]
  p_B_C: [0.08, 0, 0]             # optical centre 8 cm ahead of the IMU (m)
  pixel_sigma: 0.5                # px

model:
  kind: drag                      # drag | strapdown | constvel
  k1: 0.3                         # rotor drag (1/s)
  gravity: 9.81                   # m/s^2
  # The simulated drag and kinematics are exact, so these noises cover discretisation
  # only. drag_accel_density: with it the EKF, the window's newest state and its fixed-lag
  # output all keep their mean NEES inside the 95% band over 20 seeds (tests/test_ekf.cc,
  # test_smoother.cc), each 0.3 or more from an edge (0.001: the EKF's vehicle NEES 16.9
  # against 17.5; 0.003: the fixed-lag vehicle 12.4 against 12.7). The two integration
  # noises measured the same at 1e-5.
  drag_accel_density: 0.0015      # m/s^2/sqrt(Hz), uncertainty of the modelled v_xy rate
  angular_accel_density: 1.0      # rad/s^2/sqrt(Hz), random walk of the angular velocity state
  position_integration_density: 1.0e-4   # m/sqrt(s)
  attitude_integration_density: 5.0e-5   # rad/sqrt(s)
  accel_xy_sigma: 0.028           # m/s^2 per sample, accel-x/y drag measurement: the accelerometer's 2e-3 m/s^2/sqrt(Hz) at 200 Hz
  constvel_accel_density: 2.0     # m/s^2/sqrt(Hz), constant-velocity model only

features:
  min_tracked: 10
  max_in_state: 30
  max_failed_associations: 5
  mean_depth_m: 2.0
  min_depth_m: 0.8                # sim room: 0.1% of observed depths are below 0.7 m; 0.3 made sigma_rho 1.42 (rho < 0 within 1 sigma) and the EKF overconfident
  linearity_threshold: 0.1
  convert_to_euclidean: true

init:
  from_ground_truth: false
  static_window_s: 1.0
  static_max_gyro_std: 0.05       # rad/s
  static_max_accel_std: 0.5       # m/s^2
  # The simulated flight starts hovering, not on the ground: no zero-velocity updates
  # (the standstill detector cannot tell a hover from the ground; pipeline/standstill.h).
  standstill_zero_velocity: false
  standstill_window_s: 0.2
  standstill_max_accel_change: 0.25  # m/s^2
  standstill_max_gyro_change: 0.03   # rad/s
  standstill_sigma_v: 0.01           # m/s
  sigma_p: 0.01                   # m
  sigma_v: 0.1                    # m/s
  sigma_roll_pitch_deg: 2.0
  sigma_yaw_deg: 0.1
  sigma_w: 0.05                   # rad/s
  sigma_bg: 0.01                  # rad/s
  sigma_ba: 0.1                   # m/s^2

ekf:
  chi2_probability: 0.999
  ransac: true
  ransac_iterations: 20
  ransac_threshold_px: 2.0
  seed: 1
  output_imu_rate: false

smoother:
  window_frames: 10
  keyframes: false                # true: before the recent frames, keyframes only; other frames are dropped (vision gone, IMU joined)
  recent_frames: 3                # newest frames kept whether keyframes or not (keyframes)
  keyframe_parallax_px: 10.0      # a keyframe when the matched features moved this far on average since the last one
  keyframe_max_interval_s: 1.0    # and at least this often
  startup_frames: 20              # the first marginalisation waits for this many frames (the start's errors corrected first)
  state_stride: 0                 # 0: states at camera frames only (IMU readings in between are folded into the interval factors); n: also every n-th IMU sample
  linear_solver: DENSE_SCHUR      # window | SPARSE_NORMAL_CHOLESKY | SPARSE_SCHUR
  batch_linear_solver: SPARSE_NORMAL_CHOLESKY   # full batch | SPARSE_SCHUR | DENSE_SCHUR
  max_iterations: 50              # a safety cap: the stopping rule below ends the window's solves
  function_tolerance: 1.0e-5      # stop when an iteration lowers the cost by less than this fraction
  batch_max_iterations: 50        # the full batch's final solve over the whole log
  batch_function_tolerance: 1.0e-6
  startup_max_iterations: 50      # the window's solves before its first marginalisation (startup_frames)
  startup_function_tolerance: 1.0e-6
  loss: huber                     # | cauchy | none
  loss_scale_px: 2.0
  keep_lost_features: true        # a Euclidean feature that leaves the window stays in its state (until evicted or unmatched) and is matched again
  min_tracked: 20                 # new features while fewer are matched (0: features.min_tracked, the EKF's 10)
  max_features: 0                 # cap on the window's features, tracked and kept lost (0: features.max_in_state, the EKF's 30)
  batch_join_tracks: true         # the batch joins a track that came back after leaving the window to its first Euclidean point (off: a tracker reusing ids)

frontend:                         # image front end (paper section 4)
  matcher: patch                  # patch (active search in the 3-sigma ellipse of S) | orb (no motion prior)
  patch_size: 11                  # px, odd
  fast_threshold: 20              # gray levels
  grid_cols: 8                    # detection buckets: new features only in cells without a tracked one
  grid_rows: 6
  search_sigma: 3.0               # search the 3-sigma ellipse of the innovation covariance S
  max_search_radius_px: 40        # cap on the search half-size (px)
  min_ncc: 0.8                    # smallest normalised cross-correlation of a match
  warp_patch: true                # warp the first-sight patch by the predicted image motion
  orb_features: 500               # ORB keypoints per image (orb matcher)

sim:                              # a Vicon-room flight like the paper's
  duration_s: 60
  seed: 1
  trajectory: aggressive          # | replay (needs replay_file: ASL ground truth csv)
  integration_rate_hz: 1000
  k1: 0.3                         # true rotor drag (1/s)
  room_size_m: [4, 4, 3]
  landmark_density_per_m2: 3.0
  pixel_noise_px: 0.5
  outlier_fraction: 0.0
  vibration_accel_std: 0.0        # m/s^2
  vibration_gyro_std: 0.0         # rad/s
  initial_gyro_bias: [0.003, -0.002, 0.001]   # rad/s
  initial_accel_bias: [0.05, -0.03, 0.02]     # m/s^2
  max_landmark_range_m: 8.0

limits:                           # plausibility limits: the log readers refuse values beyond them
  max_accel_m_s2: 160             # |specific force| of an IMU sample (about 16 g)
  max_gyro_rad_s: 35              # |angular rate| of an IMU sample (about 2000 deg/s)
  max_position_m: 10000           # |ground-truth position|
  max_speed_m_s: 100              # |ground-truth velocity|
  pixel_margin_px: 100            # feature pixels may lie this far outside the image
  max_time_jump_s: 3600           # forward step between consecutive stamps of one stream
