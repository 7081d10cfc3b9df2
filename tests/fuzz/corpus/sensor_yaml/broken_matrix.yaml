%YAML:1.0
sensor_type: camera
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0]
rate_hz: -20
resolution: [752]
camera_model: pinhole
intrinsics: [458.654, .nan, 367.215, 248.375]
distortion_model: equidistant
distortion_coefficients: [1e200, 0, 0, 0]
