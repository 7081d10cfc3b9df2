#pragma once
/// \file
/// Detection of the initial standstill: how long a log that starts at rest stays at rest.

#include <cstdint>
#include <vector>

#include "vif/core/config.h"
#include "vif/io/log_types.h"

namespace vif {

/// The first stamp (ns) at which the vehicle is no longer at rest, from the IMU alone and
/// causally: with \f$ \bar a(t), \bar\omega(t) \f$ the means of the raw specific force and
/// angular rate (IMU frame) over the trailing `init.standstill_window_s` ending at t, and
/// \f$ \bar a_0, \bar\omega_0 \f$ those of the first window after t0, the vehicle is at rest
/// while \f$ |\bar a(t) - \bar a_0| \le \f$ `standstill_max_accel_change` and
/// \f$ |\bar\omega(t) - \bar\omega_0| \le \f$ `standstill_max_gyro_change`. Window means
/// average the rotor vibration away (on EuRoC V1_01: per-sample accel std 1.1 m/s², 0.2 s
/// means within 0.14 m/s² of the start until take-off).
///
/// Only the initial standstill: once moving, never at rest again (a hover has the same
/// mean specific force as the ground). Returns t0 when there is no window of IMU after t0,
/// and one past the last IMU stamp when the vehicle never moves.
int64_t InitialStandstillEnd(const std::vector<ImuSample>& imu, int64_t t0_ns, const InitConfig& init);

}  // namespace vif
