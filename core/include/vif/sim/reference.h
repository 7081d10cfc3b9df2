#pragma once
/// \file
/// Differentially flat references for the flight simulator: position
/// \f$ p_{ref}(t) \f$ in W with its first four derivatives, and yaw
/// \f$ \psi_{ref}(t) \f$ with two. A quadrotor can follow any such C^4 curve, so
/// the controller in quadrotor.h gets its feed-forward terms from here.
///
/// Two kinds: the built-in "aggressive indoor" flight (hover, then a Lissajous-like
/// sum of sinusoids faded in by a C^4 blend) and a smoothing quintic B-spline fitted
/// to a recorded trajectory (replay).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <string>
#include <vector>

#include "vif/io/log_types.h"

namespace vif::sim {

/// Flat outputs at one instant: position (m) and its derivatives in W
/// (velocity m/s, acceleration m/s², jerk m/s³, snap m/s⁴), yaw ψ (rad, about W z)
/// and its first two derivatives.
struct FlatOutput {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d j_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d s_W = Eigen::Vector3d::Zero();
  double yaw = 0;
  double yaw_rate = 0;
  double yaw_acc = 0;
};

/// A reference curve, defined on [0, duration()] seconds since the start of the flight
/// (outside that interval the underlying functions are extrapolated).
class Reference {
 public:
  virtual ~Reference() = default;
  /// Flat outputs at time `t_s` (s since the start).
  virtual FlatOutput Evaluate(double t_s) const = 0;
  /// Length of the reference (s).
  virtual double duration() const = 0;
};

/// An axis-aligned box in W (m): the flight room.
struct Box {
  Eigen::Vector3d min_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d size() const { return max_W - min_W; }
  Eigen::Vector3d center() const { return 0.5 * (min_W + max_W); }
  /// Smallest distance from `p_W` to any face; negative when outside (m).
  double Margin(const Eigen::Vector3d& p_W) const {
    return std::min((p_W - min_W).minCoeff(), (max_W - p_W).minCoeff());
  }
};

/// The built-in aggressive indoor flight. Hovers still at the room centre for
/// `hover_s` seconds, then blends in (C^4 smoothstep over `ramp_s`) the offset
/// \f$ \delta p_i(t) = o_i + \sum_k A_{ik} \sin(\omega_{ik} t + \phi_{ik}) \f$ whose
/// amplitudes scale with the room: peaks of about 1.5 g, rates of a couple of hundred
/// deg/s at the fastest. The motion keeps to the back part of the room (offset o_x < 0)
/// and the heading looks at a point beyond the front (+x) wall plus a ±0.5 rad wobble,
/// so a front camera (along body x) always sees a wall from a distance. The reference
/// stays inside the room shrunk by `margin_m` on every side; W heading = start heading.
class AggressiveIndoorReference : public Reference {
 public:
  AggressiveIndoorReference(const Box& room, double duration_s, double hover_s = 1.5, double ramp_s = 3.0,
                            double margin_m = 0.6);
  FlatOutput Evaluate(double t_s) const override;
  double duration() const override { return duration_s_; }

 private:
  /// One sinusoid A sin(ω t + φ) on one output (axis 0..2 = x, y, z; 3 = yaw).
  struct Component {
    int axis;
    double amplitude;
    double omega;
    double phase;
  };
  Eigen::Vector3d center_W_;
  double offset_x_ = 0;        ///< centre of the motion in x relative to the room centre (m)
  Eigen::Vector2d look_at_W_;  ///< the heading target, beyond the front wall (m)
  double duration_s_;
  double hover_s_;
  double ramp_s_;
  std::vector<Component> components_;
};

/// A smoothing quintic (degree 5, hence C^4) uniform B-spline fitted by
/// regularised least squares to recorded positions and yaw. Used to replay a real
/// trajectory: the controller tracks the fit, not the raw (noisy) samples.
class SplineReference : public Reference {
 public:
  /// Fits positions and unwrapped yaw of `poses` (times relative to the first pose).
  /// Yaw is the heading of whichever axis of the body frame B (q_W_B = q · q_B_I⁻¹,
  /// the recorded frame being I) stays most horizontal over the flight.
  /// `knot_spacing_s` sets the smoothness; `smoothing` weighs the squared third
  /// differences of the control points against the data. Throws InputError (naming
  /// `source`) when there are too few poses or the times do not increase.
  SplineReference(const std::vector<TrajectoryPose>& poses, const Eigen::Quaterniond& q_B_I, const std::string& source,
                  double knot_spacing_s = 0.2, double smoothing = 1e-2);
  FlatOutput Evaluate(double t_s) const override;
  double duration() const override { return duration_s_; }
  /// RMS distance of the fit from the recorded positions (m).
  double fit_rms_m() const { return fit_rms_m_; }

 private:
  double duration_s_ = 0;
  double knot_spacing_s_ = 0.1;
  Eigen::MatrixXd control_;  ///< (segments + 5) x 4: x, y, z, yaw
  double fit_rms_m_ = 0;
};

}  // namespace vif::sim
