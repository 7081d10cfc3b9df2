ekf: {max_features: -1, chi2_gate: .inf
sim: [
