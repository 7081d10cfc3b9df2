imu:
  sensor_yaml: $LOG/mav0/imu0/sensor.yaml
  rate_hz: 1e400
imu:
  q_B_I: [1, 0, 0]
unknown_key: 3
