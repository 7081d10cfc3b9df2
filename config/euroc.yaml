# vif: the EuRoC MAV rig (AscTec Firefly, VI-Sensor). Load with the log folder,
# e.g. LoadConfig("config/euroc.yaml", "/data/V1_01_easy"); $LOG is that folder.
# Noise densities, rate, intrinsics and the camera extrinsics come from the log's
# sensor.yaml files; keys given here beside sensor_yaml override them.

imu:
  sensor_yaml: $LOG/mav0/imu0/sensor.yaml
  # IMU frame I -> thrust-aligned body B (rows = B's axes in I). The VI-Sensor's x
  # axis points roughly up. z_B is the mean specific force of the whole V1_01_easy
  # flight, [9.1912, 0.0239, -3.3057] m/s^2 normalised (19.8 deg from x_I: the thrust
  # axis). Yaw: x_B is the camera's optical axis (about z_I) made orthogonal to z_B,
  # so that, as on the AR.Drone, the camera looks along body x; y_B = z_B x x_B.
  R_B_I: [0.33843034922412962,   0.00087952052075453287,  0.94099103352140789,
          0.0025988140623257614, -0.99999662307703296,    0,
          0.94098785586717493,   0.0024454607304378864,  -0.33843149208120799]
  max_gap_s: 0.02
  # Rotor vibration, not the datasheet's 1.7e-4: high-passed gyro std in V1_01's flight is
  # 0.02-0.05 rad/s at 200 Hz (0.003 rad/s/sqrt(Hz)). With the datasheet value the drag
  # model's gyro rows claim 15x too much, and the chi2 gate refused 69 % of the readings.
  gyro_noise_density: 0.003

camera:
  sensor_yaml: $LOG/mav0/cam0/sensor.yaml   # 752x480, radtan, 20 Hz, T_BS = T_I_C
  pixel_sigma: 1.0

model:
  kind: drag
  accel_xy_sigma: 0.6            # vif calibrate-drag's residual sigma per raw sample on V1_01 (0.63, 0.51 m/s^2)
  k1: 0.2                        # 1/s; a fit on this kind of flight gives 0.1 - 0.25
  drag_accel_density: 0.15       # real rotor drag is not the exact -k1 v of the simulator (R^2 ~0.4 on V1_01)
  attitude_integration_density: 0.006
  position_integration_density: 1.0e-3

features:
  mean_depth_m: 3.0              # Vicon room 1 is larger than the AR.Drone's room
  min_depth_m: 0.5

frontend:
  max_search_radius_px: 60       # 752x480 at 20 Hz
  orb_features: 2000             # ORB keypoints per 752x480 image (orb matcher)

init:
  # on the ground with rotors spinning: V1_01's first second has gyro std up to
  # 0.08 rad/s and accel std up to 1.1 m/s^2 (vibration)
  static_max_gyro_std: 0.15
  static_max_accel_std: 1.5
  # V1_01 stands on the ground for 5.1 s before take-off: zero-velocity updates until the
  # 0.2 s means of accel / gyro leave their start values by 0.25 m/s^2 / 0.03 rad/s (on the
  # ground they stay within 0.14 / 0.01). Without them the smoother explains the drag
  # model's ground-contact readings as slow motion and puts every feature at infinity.
  standstill_zero_velocity: true

smoother:
  # 20 Hz: consecutive frames hold little parallax. Before the 3 newest frames the window
  # keeps keyframes only (10 px of mean feature motion since the last, a feature to start,
  # or 1 s); the others are dropped, their IMU joined into one interval. Semi-real V1_01
  # seeds 1-5, posyaw, at 30 features: 0.047 / 0.054 / 0.050 / 0.046 / 0.041 m, consecutive frames
  # 0.053 / 0.058 / 0.055 / 0.054 / 0.055 m.
  keyframes: true
  # The room's walls come back into view again and again: a feature kept while out of view
  # is matched again and closes the loop. With 100 (the EKF's 30 before), seeds 1-5:
  # 0.041 / 0.039 / 0.037 / 0.037 / 0.040 m, 0.75 / 0.67 / 0.73 / 0.64 / 0.71 x the EKF;
  # 45 against 14 ms per image. (The EKF at 100 gives 0.036 / 0.042 / 0.037 / 0.042 /
  # 0.042 m on features0, but its patch search from images then matches with a precision
  # of 0.972 against 0.993, so it keeps 30.)
  max_features: 100
