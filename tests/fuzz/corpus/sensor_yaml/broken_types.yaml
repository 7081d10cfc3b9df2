T_BS: {cols: 4, rows: 4, data: [1e309, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}
rate_hz: [200]
gyroscope_noise_density: *a
