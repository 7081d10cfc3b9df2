#include "vif/sim/reference.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <array>
#include <cmath>

#include "vif/core/error.h"

namespace vif::sim {
namespace {

constexpr int kDegree = 5;           // quintic: C^4, so snap is continuous
constexpr int kOrder = kDegree + 1;  // control points per segment
constexpr int kDerivatives = 5;      // value and derivatives 1..4
// The fit solves for one control point per knot interval, so its size follows the span of
// the poses, not their number: 20000 intervals (4000 s at the default 0.2 s spacing)
// bound its memory and time, and keep the interval count far inside int.
constexpr double kMaxSegments = 2e4;

/// Value and first four derivatives of a scalar function of time.
using Jet5 = std::array<double, kDerivatives>;

/// Leibniz rule: derivatives of the product f·g up to order 4.
Jet5 Product(const Jet5& f, const Jet5& g) {
  static constexpr std::array<std::array<double, kDerivatives>, kDerivatives> kBinomial{
      {{1, 0, 0, 0, 0}, {1, 1, 0, 0, 0}, {1, 2, 1, 0, 0}, {1, 3, 3, 1, 0}, {1, 4, 6, 4, 1}}};
  Jet5 out{};
  for (int n = 0; n < kDerivatives; ++n)
    for (int k = 0; k <= n; ++k) out[n] += kBinomial[n][k] * f[k] * g[n - k];
  return out;
}

/// C^4 smoothstep from 0 (t <= 0) to 1 (t >= T): \f$ s(\tau) = \tau^5 (126 - 420\tau +
/// 540\tau^2 - 315\tau^3 + 70\tau^4) \f$, \f$ \tau = t/T \f$; derivatives 1..4 vanish at both ends.
Jet5 SmoothStep(double t, double T) {
  Jet5 out{};
  if (t <= 0) return out;
  if (t >= T) {
    out[0] = 1;
    return out;
  }
  // Coefficients of s(τ) by ascending power, then differentiated in place.
  std::array<double, 10> c{0, 0, 0, 0, 0, 126, -420, 540, -315, 70};
  const double tau = t / T;
  double scale = 1.0;
  for (int n = 0; n < kDerivatives; ++n) {
    double value = 0;
    for (int i = static_cast<int>(c.size()) - 1; i >= 0; --i) value = value * tau + c[i];
    out[n] = value * scale;
    for (size_t i = 0; i + 1 < c.size(); ++i) c[i] = c[i + 1] * static_cast<double>(i + 1);
    c.back() = 0;
    scale /= T;
  }
  return out;
}

/// A sin(ω t + φ) and its first four derivatives.
Jet5 Sinusoid(double amplitude, double omega, double phase, double t) {
  const double s = std::sin(omega * t + phase), c = std::cos(omega * t + phase);
  const double w2 = omega * omega;
  return {amplitude * s, amplitude * omega * c, -amplitude * w2 * s, -amplitude * w2 * omega * c,
          amplitude * w2 * w2 * s};
}

/// Binomial coefficient for small arguments.
double Binomial(int n, int k) {
  if (k < 0 || k > n) return 0;
  double r = 1;
  for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return r;
}

/// Basis matrix of the uniform B-spline of degree kDegree (Qin 2000): on one segment,
/// value = [1, u, ..., u^5] · M · [c_i, ..., c_{i+5}]ᵀ with u ∈ [0, 1).
/// \f$ m_{ij} = \frac{1}{k!}\binom{k}{k-i}\sum_{s=j}^{k}(-1)^{s-j}\binom{k+1}{s-j}(k-s)^{k-i} \f$.
Eigen::Matrix<double, kOrder, kOrder> BasisMatrix() {
  Eigen::Matrix<double, kOrder, kOrder> M;
  double factorial = 1;
  for (int i = 2; i <= kDegree; ++i) factorial *= i;
  for (int i = 0; i < kOrder; ++i)
    for (int j = 0; j < kOrder; ++j) {
      double sum = 0;
      for (int s = j; s <= kDegree; ++s)
        sum += ((s - j) % 2 ? -1.0 : 1.0) * Binomial(kDegree + 1, s - j) *
               std::pow(static_cast<double>(kDegree - s), kDegree - i);
      M(i, j) = Binomial(kDegree, kDegree - i) * sum / factorial;
    }
  return M;
}

/// Weights of the 6 control points of a segment for the r-th derivative in u, r = 0..4.
Eigen::Matrix<double, kDerivatives, kOrder> SegmentWeights(double u) {
  static const Eigen::Matrix<double, kOrder, kOrder> M = BasisMatrix();
  Eigen::Matrix<double, kDerivatives, kOrder> powers = Eigen::Matrix<double, kDerivatives, kOrder>::Zero();
  // powers(r, i) = d^r/du^r u^i.
  for (int r = 0; r < kDerivatives; ++r)
    for (int i = r; i < kOrder; ++i) {
      double falling = 1;
      for (int m = 0; m < r; ++m) falling *= (i - m);
      powers(r, i) = falling * std::pow(u, i - r);
    }
  return powers * M;
}

double Unwrap(double angle, double previous) {
  constexpr double kTwoPi = 2.0 * M_PI;
  return angle + kTwoPi * std::round((previous - angle) / kTwoPi);
}

}  // namespace

AggressiveIndoorReference::AggressiveIndoorReference(const Box& room, double duration_s, double hover_s, double ramp_s,
                                                     double margin_m)
    : center_W_(room.center()), duration_s_(duration_s), hover_s_(hover_s), ramp_s_(ramp_s) {
  // The front camera looks along +x: the flight keeps to the back of the room
  // (x in [min + margin, centre + kFrontReach * free half-extent]) and yaws towards a
  // point beyond the front wall, so the camera always sees a wall from afar.
  constexpr double kFrontReach = 0.3;
  const Eigen::Vector3d half = (0.5 * room.size()).array() - margin_m;
  const double x_half = 0.5 * (1.0 + kFrontReach) * half.x();
  offset_x_ = -0.5 * (1.0 - kFrontReach) * half.x();
  look_at_W_ = Eigen::Vector2d(center_W_.x() + 1.5 * room.size().x(), center_W_.y());
  // Fractions of the free half-extent, angular frequencies (rad/s) and phases:
  // a Lissajous-like figure with a second harmonic per axis, incommensurate so the
  // flight does not repeat. Sum of fractions per axis = 1 keeps it inside the room.
  // Axis 3 is a yaw wobble (rad) on top of the look-at heading.
  components_ = {
      {0, 0.75 * x_half, 3.1, 0.0},   {0, 0.25 * x_half, 4.4, 1.1},   {1, 0.75 * half.y(), 2.7, 0.6},
      {1, 0.25 * half.y(), 3.6, 2.3}, {2, 0.70 * half.z(), 1.3, 0.3}, {2, 0.30 * half.z(), 2.3, 1.9},
      {3, 0.35, 0.45, 0.0},           {3, 0.15, 1.30, 0.7},
  };
}

FlatOutput AggressiveIndoorReference::Evaluate(double t_s) const {
  const double t = t_s - hover_s_;
  std::array<Jet5, 4> sums{};
  sums[0][0] = offset_x_;
  if (t > 0) {
    for (const Component& c : components_) {
      const Jet5 s = Sinusoid(c.amplitude, c.omega, c.phase, t);
      for (int n = 0; n < kDerivatives; ++n) sums[c.axis][n] += s[n];
    }
  }
  const Jet5 blend = SmoothStep(t, ramp_s_);
  FlatOutput f;
  for (int axis = 0; axis < 3; ++axis) {
    const Jet5 d = Product(blend, sums[axis]);
    f.p_W[axis] = center_W_[axis] + d[0];
    f.v_W[axis] = d[1];
    f.a_W[axis] = d[2];
    f.j_W[axis] = d[3];
    f.s_W[axis] = d[4];
  }
  // Look-at heading ψ = atan2(dy, dx) of d = target − p, with
  // ψ̇ = N / D, ψ̈ = (Ṅ D − N Ḋ) / D², N = dx ḋy − dy ḋx, D = dx² + dy².
  const double dx = look_at_W_.x() - f.p_W.x(), dy = look_at_W_.y() - f.p_W.y();
  const double dx1 = -f.v_W.x(), dy1 = -f.v_W.y(), dx2 = -f.a_W.x(), dy2 = -f.a_W.y();
  const double N = dx * dy1 - dy * dx1, N1 = dx * dy2 - dy * dx2;
  const double D = dx * dx + dy * dy, D1 = 2.0 * (dx * dx1 + dy * dy1);
  const Jet5 wobble = Product(blend, sums[3]);
  f.yaw = std::atan2(dy, dx) + wobble[0];
  f.yaw_rate = N / D + wobble[1];
  f.yaw_acc = (N1 * D - N * D1) / (D * D) + wobble[2];
  return f;
}

SplineReference::SplineReference(const std::vector<TrajectoryPose>& poses, const Eigen::Quaterniond& q_B_I,
                                 const std::string& source, double knot_spacing_s, double smoothing)
    : knot_spacing_s_(knot_spacing_s) {
  if (poses.size() < 10)
    throw InputError(source, 0, "a replay needs at least 10 poses, got " + std::to_string(poses.size()));
  for (size_t i = 1; i < poses.size(); ++i)
    if (!(poses[i].t_s > poses[i - 1].t_s))
      throw InputError(source, 0, "pose times must increase (pose " + std::to_string(i) + ")");
  duration_s_ = poses.back().t_s - poses.front().t_s;
  if (duration_s_ < 1.0) throw InputError(source, 0, "a replay needs at least 1 s of poses");
  if (!(duration_s_ / knot_spacing_s_ <= kMaxSegments))
    throw InputError(source, 0,
                     "the poses span " + std::to_string(duration_s_) + " s; a replay spans at most " +
                         std::to_string(kMaxSegments * knot_spacing_s_) + " s");

  // The yaw axis: the body axis with the smallest mean |z| in W.
  std::vector<Eigen::Matrix3d> R_W_B(poses.size());
  Eigen::Vector3d mean_abs_z = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < poses.size(); ++i) {
    R_W_B[i] = (poses[i].q.normalized() * q_B_I.conjugate()).toRotationMatrix();
    mean_abs_z += R_W_B[i].row(2).cwiseAbs().transpose();
  }
  int axis = 0;
  mean_abs_z.minCoeff(&axis);

  const int segments = std::max(1, static_cast<int>(std::ceil(duration_s_ / knot_spacing_s_)));
  const int n_control = segments + kDegree;
  const int n = static_cast<int>(poses.size());
  Eigen::MatrixXd targets(n, 4);
  std::vector<Eigen::Triplet<double>> a_entries;
  a_entries.reserve(static_cast<size_t>(n) * kOrder);
  double yaw_previous = 0;
  for (int i = 0; i < n; ++i) {
    const double t = poses[i].t_s - poses.front().t_s;
    const int seg = std::min(segments - 1, static_cast<int>(std::floor(t / knot_spacing_s_)));
    const auto w = SegmentWeights(t / knot_spacing_s_ - seg);
    for (int j = 0; j < kOrder; ++j) a_entries.emplace_back(i, seg + j, w(0, j));
    const Eigen::Vector3d heading = R_W_B[i].col(axis);
    const double yaw = std::atan2(heading.y(), heading.x());
    yaw_previous = (i == 0) ? yaw : Unwrap(yaw, yaw_previous);
    targets.row(i) << poses[i].p.transpose(), yaw_previous;
  }
  Eigen::SparseMatrix<double> A(n, n_control);
  A.setFromTriplets(a_entries.begin(), a_entries.end());

  // Regulariser: third differences of the control points (a jerk penalty), weighted per
  // control point so `smoothing` does not depend on the sample rate.
  std::vector<Eigen::Triplet<double>> d_entries;
  for (int r = 0; r + 3 < n_control; ++r) {
    d_entries.emplace_back(r, r, -1.0);
    d_entries.emplace_back(r, r + 1, 3.0);
    d_entries.emplace_back(r, r + 2, -3.0);
    d_entries.emplace_back(r, r + 3, 1.0);
  }
  Eigen::SparseMatrix<double> D(std::max(1, n_control - 3), n_control);
  D.setFromTriplets(d_entries.begin(), d_entries.end());
  const double lambda = smoothing * static_cast<double>(n) / n_control;

  const Eigen::SparseMatrix<double> normal =
      Eigen::SparseMatrix<double>(A.transpose() * A) + lambda * Eigen::SparseMatrix<double>(D.transpose() * D);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(normal);
  if (solver.info() != Eigen::Success)
    throw InputError(source, 0,
                     "cannot fit a spline to the poses (gaps longer than " + std::to_string(knot_spacing_s_) + " s?)");
  control_ = solver.solve(Eigen::MatrixXd(A.transpose() * targets));
  const Eigen::MatrixXd fitted = A * control_;
  fit_rms_m_ = std::sqrt((fitted.leftCols<3>() - targets.leftCols<3>()).rowwise().squaredNorm().mean());
}

FlatOutput SplineReference::Evaluate(double t_s) const {
  const int segments = static_cast<int>(control_.rows()) - kDegree;
  const int seg = std::clamp(static_cast<int>(std::floor(t_s / knot_spacing_s_)), 0, segments - 1);
  const auto w = SegmentWeights(t_s / knot_spacing_s_ - seg);
  const Eigen::Matrix<double, kDerivatives, 4> d = w * control_.middleRows<kOrder>(seg);
  FlatOutput f;
  const double ih = 1.0 / knot_spacing_s_;
  f.p_W = d.row(0).head<3>().transpose();
  f.v_W = ih * d.row(1).head<3>().transpose();
  f.a_W = ih * ih * d.row(2).head<3>().transpose();
  f.j_W = ih * ih * ih * d.row(3).head<3>().transpose();
  f.s_W = ih * ih * ih * ih * d.row(4).head<3>().transpose();
  f.yaw = d(0, 3);
  f.yaw_rate = ih * d(1, 3);
  f.yaw_acc = ih * ih * d(2, 3);
  return f;
}

}  // namespace vif::sim
