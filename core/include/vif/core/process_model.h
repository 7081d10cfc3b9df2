#pragma once
/// \file
/// The discrete process model \f$ x_{k+1} = f(x_k, u_k, \Delta t) \f$ and its process
/// noise, written once: the EKF prediction and the smoother's process residual both
/// call PropagateState and ProcessNoiseCovariance.
///
/// Frames: W world (z up, \f$ g_W = [0, 0, -g] \f$), B thrust-aligned body. The IMU
/// sample \f$ u = (\omega^m_B, a^m_B) \f$ has already been rotated from I into B.
///
/// Continuous model (models.md, paper eq. 1), with a body acceleration
/// \f$ a_B(x, u) \f$ and an effective angular rate \f$ \bar\omega \f$ per variant:
/// \f[ \dot p = R v,\quad \dot v = a_B + R^\top g_W - \bar\omega \times v,\quad
///     \dot q = \tfrac12 q \otimes [0, \bar\omega] \f]
/// - drag (paper): \f$ a_B = [-k_1 v_x,\ -k_1 v_y,\ a^m_z - b_{a,z}] \f$,
///   \f$ \bar\omega = \omega \f$ (a state, random walk \f$ \dot\omega = \eta_\omega \f$);
/// - strapdown: \f$ a_B = a^m - b_a \f$, \f$ \bar\omega = \omega^m - b_g \f$, and the
///   \f$ \omega \f$ block just carries \f$ \bar\omega \f$ (the gyro is an input, not a measurement);
/// - constvel (Civera's vision-only model): \f$ a_B = 0 \f$, no gravity, \f$ \bar\omega = \omega \f$.
///
/// Discretisation over \f$ \Delta t \f$ (one IMU interval), zero-order hold on u and
/// \f$ \bar\omega \f$; a second-order Taylor step in p (using \f$ \ddot p = R a_B + g_W \f$,
/// in which the Coriolis term cancels), first order in v, exact exponential map on q:
/// \f[ p' = p + \Delta t\, R v + \tfrac12 \Delta t^2 (R a_B + g_W),\qquad
///     v' = v + \Delta t\,(a_B + R^\top g_W - \bar\omega\times v),\qquad
///     q' = q \otimes \mathrm{Exp}(\bar\omega \Delta t) \f]
/// biases constant (random walks). Jacobians are with respect to the right-perturbed
/// 18-dimensional error state of state.h.
///
/// Noise: an 18-vector \f$ n = [n_a, n_\omega, n_p, n_\theta, n_{bg}, n_{ba}] \f$ held
/// over the interval, with \f$ n_a \f$ (m/s², body) entering v by \f$ \Delta t \f$ and p by
/// \f$ \tfrac12 \Delta t^2 R \f$; \f$ n_\omega \f$ the ω random walk (drag, constvel) or the gyro
/// white noise (strapdown, entering θ through \f$ J_r \Delta t \f$); \f$ n_p, n_\theta \f$ a small
/// integration noise that keeps \f$ Q \f$ full rank (so the smoother can whiten the
/// process residual with the very Q the EKF uses); bias random walks.

#include <Eigen/Core>

#include "vif/core/config.h"
#include "vif/core/state.h"

namespace vif {

/// Parameters of the discrete process model (everything f and Q depend on).
struct ProcessModelParams {
  ProcessModelKind kind = ProcessModelKind::kDrag;
  double k1 = 0.3;       ///< rotor drag (1/s)
  double gravity = 9.81;  ///< m/s²
  double drag_accel_density = 0.3;       ///< m/s²/√Hz on v̇_x, v̇_y (drag model)
  double accel_noise_density = 2e-3;     ///< m/s²/√Hz on the accelerometer inputs
  double angular_accel_density = 1.0;    ///< rad/s²/√Hz, ω random walk (drag, constvel)
  double gyro_noise_density = 2e-4;      ///< rad/s/√Hz (strapdown gyro input)
  double gyro_random_walk = 2e-5;        ///< rad/s²/√Hz
  double accel_random_walk = 3e-3;       ///< m/s³/√Hz
  double position_integration_density = 1e-3;  ///< m/√s
  double attitude_integration_density = 1e-4;  ///< rad/√s
  double constvel_accel_density = 2.0;   ///< m/s²/√Hz (constvel)

  static ProcessModelParams FromConfig(const Config& c);
};

/// One IMU sample rotated into the body frame B.
template <typename T>
struct BodyImu {
  Vec3<T> w_B = Vec3<T>::Zero();  ///< gyro reading (rad/s)
  Vec3<T> a_B = Vec3<T>::Zero();  ///< accelerometer reading, specific force (m/s²)
};

using ProcessJacobian = Eigen::Matrix<double, Tangent::kDim, Tangent::kDim>;

/// Noise layout of the process model (offsets into the 18-vector n).
struct ProcessNoiseIndex {
  static constexpr int kA = 0;
  static constexpr int kW = 3;
  static constexpr int kP = 6;
  static constexpr int kTheta = 9;
  static constexpr int kBg = 12;
  static constexpr int kBa = 15;
  static constexpr int kDim = 18;
};

/// \f$ x' = f(x, u, \Delta t, n) \f$ with optional \f$ F = \partial x'/\partial x \f$ and
/// \f$ G = \partial x'/\partial n \f$ (both in tangent coordinates of the right-perturbed state).
/// `noise` (ProcessNoiseIndex layout) is zero when null: the estimators propagate the
/// mean; a given n is how Monte-Carlo tests and the G check draw a noisy step.
template <typename T>
VehicleState<T> PropagateState(const ProcessModelParams& m, const VehicleState<T>& x,
                               const BodyImu<T>& u, double dt,
                               Eigen::Matrix<T, 18, 18>* d_next_d_curr = nullptr,
                               Eigen::Matrix<T, 18, 18>* d_next_d_noise = nullptr,
                               const Eigen::Matrix<T, 18, 1>* noise = nullptr) {
  using N = ProcessNoiseIndex;
  using M3 = Mat3<T>;
  const T h(dt);
  const M3 R = x.q_W_B.toRotationMatrix();
  const bool strapdown = m.kind == ProcessModelKind::kStrapdown;
  const bool constvel = m.kind == ProcessModelKind::kConstVel;
  const Vec3<T> g_W(T(0), T(0), constvel ? T(0) : T(-m.gravity));

  // Body acceleration a_B and its Jacobians A_v = ∂a_B/∂v, A_ba = ∂a_B/∂b_a.
  Vec3<T> a_B = Vec3<T>::Zero();
  M3 A_v = M3::Zero();
  M3 A_ba = M3::Zero();
  switch (m.kind) {
    case ProcessModelKind::kDrag:
      a_B << T(-m.k1) * x.v_B.x(), T(-m.k1) * x.v_B.y(), u.a_B.z() - x.b_a.z();
      A_v(0, 0) = A_v(1, 1) = T(-m.k1);
      A_ba(2, 2) = T(-1);
      break;
    case ProcessModelKind::kStrapdown:
      a_B = u.a_B - x.b_a;
      A_ba = -M3::Identity();
      break;
    case ProcessModelKind::kConstVel:
      a_B.setZero();
      break;
  }
  Vec3<T> w_bar = strapdown ? Vec3<T>(u.w_B - x.b_g) : x.w_B;
  if (noise) {
    a_B += noise->template segment<3>(N::kA);
    if (strapdown) w_bar += noise->template segment<3>(N::kW);
  }
  const Vec3<T> phi = w_bar * h;

  VehicleState<T> y;
  const Vec3<T> body_step = h * x.v_B + T(0.5) * h * h * a_B;  // Δt v + ½Δt² a_B
  y.p_W_B = x.p_W_B + R * body_step + T(0.5) * h * h * g_W;
  y.v_B = x.v_B + h * (a_B + R.transpose() * g_W - w_bar.cross(x.v_B));
  y.q_W_B = (x.q_W_B * ExpQuat<T>(phi)).normalized();
  y.w_B = w_bar;
  y.b_g = x.b_g;
  y.b_a = x.b_a;
  if (noise) {
    if (!strapdown) y.w_B += noise->template segment<3>(N::kW);
    y.p_W_B += noise->template segment<3>(N::kP);
    y.q_W_B = (y.q_W_B * ExpQuat<T>(Vec3<T>(noise->template segment<3>(N::kTheta)))).normalized();
    y.b_g += noise->template segment<3>(N::kBg);
    y.b_a += noise->template segment<3>(N::kBa);
  }

  if (d_next_d_curr || d_next_d_noise) {
    const M3 I = M3::Identity();
    const M3 Jr = RightJacobian<T>(phi);
    // ∂w̄/∂ω and ∂w̄/∂b_g.
    const M3 Wbar_w = strapdown ? M3::Zero() : I;
    const M3 Wbar_bg = strapdown ? M3(-I) : M3::Zero();
    const M3 V_wbar = h * Hat<T>(x.v_B);  // ∂(-w̄ × v)Δt/∂w̄ = Δt [v]×
    if (d_next_d_curr) {
      auto& F = *d_next_d_curr;
      F.setZero();
      const int P = Tangent::kP, V = Tangent::kV, Q = Tangent::kTheta, W = Tangent::kW,
                BG = Tangent::kBg, BA = Tangent::kBa;
      F.template block<3, 3>(P, P) = I;
      F.template block<3, 3>(P, V) = R * (h * I + T(0.5) * h * h * A_v);
      F.template block<3, 3>(P, Q) = -R * Hat<T>(body_step);
      F.template block<3, 3>(P, BA) = T(0.5) * h * h * R * A_ba;
      F.template block<3, 3>(V, V) = I + h * (A_v - Hat<T>(w_bar));
      F.template block<3, 3>(V, Q) = h * Hat<T>(Vec3<T>(R.transpose() * g_W));
      F.template block<3, 3>(V, W) = V_wbar * Wbar_w;
      F.template block<3, 3>(V, BG) = V_wbar * Wbar_bg;
      F.template block<3, 3>(V, BA) = h * A_ba;
      F.template block<3, 3>(Q, Q) = ExpMat<T>(phi).transpose();
      F.template block<3, 3>(Q, W) = h * Jr * Wbar_w;
      F.template block<3, 3>(Q, BG) = h * Jr * Wbar_bg;
      F.template block<3, 3>(W, W) = Wbar_w;
      F.template block<3, 3>(W, BG) = Wbar_bg;
      F.template block<3, 3>(BG, BG) = I;
      F.template block<3, 3>(BA, BA) = I;
    }
    if (d_next_d_noise) {
      auto& G = *d_next_d_noise;
      G.setZero();
      G.template block<3, 3>(Tangent::kP, N::kA) = T(0.5) * h * h * R;
      G.template block<3, 3>(Tangent::kV, N::kA) = h * I;
      if (strapdown) {
        G.template block<3, 3>(Tangent::kTheta, N::kW) = h * Jr;
        G.template block<3, 3>(Tangent::kV, N::kW) = V_wbar;
        G.template block<3, 3>(Tangent::kW, N::kW) = I;
      } else {
        G.template block<3, 3>(Tangent::kW, N::kW) = I;
      }
      G.template block<3, 3>(Tangent::kP, N::kP) = I;
      G.template block<3, 3>(Tangent::kTheta, N::kTheta) = I;
      G.template block<3, 3>(Tangent::kBg, N::kBg) = I;
      G.template block<3, 3>(Tangent::kBa, N::kBa) = I;
    }
  }
  return y;
}

/// Variances of the 18 noise components held over \f$ \Delta t \f$ (per ProcessNoiseIndex).
/// A white density σ (unit/√Hz) on a rate held over Δt has variance σ²/Δt for
/// the acceleration-like inputs (n_a, strapdown gyro); random walks and the
/// integration noise accumulate σ²Δt directly on the state.
Eigen::Matrix<double, 18, 1> ProcessNoiseVariances(const ProcessModelParams& m, double dt);

/// \f$ Q = G\,\mathrm{diag}(\sigma^2)\,G^\top \f$, the discrete process-noise covariance of
/// \f$ x_{k+1} \boxminus f(x_k, u_k) \f$, full rank. G must come from PropagateState.
ProcessJacobian ProcessNoiseCovariance(const ProcessModelParams& m, double dt,
                                       const ProcessJacobian& G);

}  // namespace vif
