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
/// Discretisation over \f$ \Delta t \f$ (one IMU interval): zero-order hold on u (the
/// runner passes the samples either side interpolated at the interval's midpoint), on
/// \f$ \bar\omega \f$ and on \f$ a_B \f$, body rotation
/// \f$ E = \mathrm{Exp}(\phi) \f$, \f$ \phi = \bar\omega\Delta t \f$, applied exactly. Writing
/// the velocity in W (no Coriolis there) and rotating into \f$ B_{k+1} \f$:
/// \f[ v' = E^\top (v + \Delta t\, R^\top g_W) + \Delta t\,\Gamma_1(\phi)\, a_B,\qquad
///     p' = p + R\,(\Delta t\, v + \Delta t^2\,\Gamma_2(\phi)\, a_B) + \tfrac12 \Delta t^2 g_W,\qquad
///     q' = q \otimes \mathrm{Exp}(\phi) \f]
/// with \f$ \Gamma_1 = \int_0^1 \mathrm{Exp}(-s\phi)\,ds = J_r(\phi) \approx I - \tfrac12[\phi]_\times
/// + \tfrac16[\phi]_\times^2 \f$ and \f$ \Gamma_2 = \int_0^1 (1-s)\,\mathrm{Exp}(s\phi)\,ds \approx
/// \tfrac12 I + \tfrac16[\phi]_\times \f$ (series to \f$ O(\phi^3), O(\phi^2) \f$). Gravity, the
/// rotation of v and the rotating thrust are exact for constant inputs. The drag, which
/// changes within the step with v, is taken at the midpoint velocity
/// \f$ v_m = v + \tfrac12\Delta t\,(-\omega\times v + a_B(v) + R^\top g_W) \f$ (an Euler half-step),
/// \f$ a_{B,xy} = -k_1 v_{m,xy} \f$: second order, where the start velocity would lag the drag
/// by half a step (on noise-free simulated data that biased \f$ b_{a,z} \f$ by 3 mm/s² and
/// left the window's velocity and \f$ b_a \f$ overconfident). Compared with the
/// Euler step \f$ v' = v + \Delta t(a_B + R^\top g_W - \bar\omega\times v) \f$ this removes the
/// half-step attitude lag of the gravity direction (≈ 0.4° at 3 rad/s, 200 Hz).
/// Biases constant (random walks). Jacobians are with respect to the right-perturbed
/// 18-dimensional error state of state.h and are the exact derivatives of this map.
///
/// Noise: an 18-vector \f$ n = [n_a, n_\omega, n_p, n_\theta, n_{bg}, n_{ba}] \f$ held
/// over the interval, with \f$ n_a \f$ (m/s², body) added to \f$ a_B \f$ (entering v by
/// \f$ \Delta t\,\Gamma_1 \f$, p by \f$ \Delta t^2 R\,\Gamma_2 \f$); \f$ n_\omega \f$ the gyro white noise
/// (strapdown: added to \f$ \bar\omega \f$) or the increment of the ω random walk (drag,
/// constvel: \f$ \omega' = \omega + n_\omega \f$). The increment is a ramp over the interval, so the
/// body turns by \f$ (\omega + \tfrac12 n_\omega)\Delta t \f$: Q then correlates θ' with ω'
/// (\f$ \mathrm{Cov}(\delta\theta', \delta\omega') \approx \tfrac12\Delta t\,\sigma_\omega^2\Delta t \f$), and the
/// gyro update at the end of the interval moves the attitude by half a step of the rate
/// change — the trapezoidal rotation, without which the attitude lags by
/// \f$ \tfrac12\Delta t\,\omega \f$. \f$ n_p, n_\theta \f$ are a small integration noise that keeps
/// \f$ Q \f$ full rank (so the smoother can whiten the process residual with the very Q the
/// EKF uses); bias random walks.

#include <Eigen/Core>

#include "vif/core/model_config.h"
#include "vif/core/state.h"

namespace vif {

struct Config;

/// Parameters of the discrete process model (everything f and Q depend on), taken from
/// the `model` and `imu` sections of the run configuration.
struct ProcessModelParams {
  /// The shipped model: the defaults of ModelConfig and ImuConfig.
  ProcessModelParams() : ProcessModelParams(ModelConfig{}, ImuConfig{}) {}
  /// The model that `model` and `imu` describe.
  ProcessModelParams(const ModelConfig& model, const ImuConfig& imu);
  /// The model of a run's config (its `model` and `imu` sections).
  static ProcessModelParams FromConfig(const Config& c);

  ProcessModelKind kind;                ///< which model
  double k1;                            ///< rotor drag (1/s)
  double gravity;                       ///< m/s²
  double drag_accel_density;            ///< m/s²/√Hz on v̇_x, v̇_y (drag model)
  double accel_noise_density;           ///< m/s²/√Hz on the accelerometer inputs
  double angular_accel_density;         ///< rad/s²/√Hz, ω random walk (drag, constvel)
  double gyro_noise_density;            ///< rad/s/√Hz (strapdown gyro input)
  double gyro_random_walk;              ///< rad/s²/√Hz
  double accel_random_walk;             ///< m/s³/√Hz
  double position_integration_density;  ///< m/√s
  double attitude_integration_density;  ///< rad/√s
  double constvel_accel_density;        ///< m/s²/√Hz (constvel)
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
VehicleState<T> PropagateState(const ProcessModelParams& m, const VehicleState<T>& x, const BodyImu<T>& u, double dt,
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

  const Vec3<T> g_B = R.transpose() * g_W;
  // Body acceleration a_B and its Jacobians A_v = ∂a_B/∂v, A_θ = ∂a_B/∂δθ, A_ω = ∂a_B/∂ω,
  // A_ba = ∂a_B/∂b_a.
  Vec3<T> a_B = Vec3<T>::Zero();
  M3 A_v = M3::Zero();
  M3 A_theta = M3::Zero();
  M3 A_w = M3::Zero();
  M3 A_ba = M3::Zero();
  switch (m.kind) {
    case ProcessModelKind::kDrag: {
      // The drag at the midpoint velocity v_m (see the file comment).
      M3 K = M3::Zero();  // ∂(drag)/∂v: diag(-k1, -k1, 0)
      K(0, 0) = K(1, 1) = T(-m.k1);
      const Vec3<T> thrust(T(0), T(0), u.a_B.z() - x.b_a.z());
      const Vec3<T> v_mid = x.v_B + T(0.5) * h * (-x.w_B.cross(x.v_B) + K * x.v_B + thrust + g_B);
      a_B = K * v_mid + thrust;
      A_v = K * (M3::Identity() + T(0.5) * h * (-Hat<T>(x.w_B) + K));
      A_theta = T(0.5) * h * K * Hat<T>(g_B);  // ∂g_B/∂δθ = [g_B]×
      A_w = T(0.5) * h * K * Hat<T>(x.v_B);    // ∂(-ω×v)/∂ω = [v]×
      A_ba(2, 2) = T(-1);                      // b_a,z reaches v_m only in z, which K drops
      break;
    }
    case ProcessModelKind::kStrapdown:
      a_B = u.a_B - x.b_a;
      A_ba = -M3::Identity();
      break;
    case ProcessModelKind::kConstVel:
      a_B.setZero();
      break;
  }
  // ω̄ carried into the next state, and the rate the interval rotates with: n_ω is
  // the held gyro noise (strapdown) or the ω random-walk increment, taken as a ramp
  // over the interval, so its mean ½n_ω rotates the body (drag, constvel).
  const Vec3<T> w_bar = strapdown ? Vec3<T>(u.w_B - x.b_g) : x.w_B;
  const T n_w_gain(strapdown ? 1.0 : 0.5);  // ∂w_rot/∂n_ω
  Vec3<T> w_rot = w_bar;
  if (noise) {
    a_B += noise->template segment<3>(N::kA);
    w_rot += n_w_gain * noise->template segment<3>(N::kW);
  }
  const Vec3<T> phi = w_rot * h;
  const M3 W_phi = Hat<T>(phi);
  const M3 E_T = ExpMat<T>(phi).transpose();  // R_{B_k+1 B_k}
  // Γ1 ≈ ∫₀¹ Exp(-sφ) ds = J_r(φ) and Γ2 ≈ ∫₀¹ (1-s) Exp(sφ) ds, to O(φ³) and O(φ²).
  const M3 Gamma1 = M3::Identity() - T(0.5) * W_phi + (T(1) / T(6)) * W_phi * W_phi;
  const M3 Gamma2 = T(0.5) * M3::Identity() + (T(1) / T(6)) * W_phi;
  const Vec3<T> v_end = E_T * (x.v_B + h * g_B);  // start velocity and Δt·g, in B_{k+1}

  VehicleState<T> y;
  const Vec3<T> body_step = h * x.v_B + h * h * (Gamma2 * a_B);  // Δt v + Δt² Γ2 a_B
  y.p_W_B = x.p_W_B + R * body_step + T(0.5) * h * h * g_W;
  y.v_B = v_end + h * (Gamma1 * a_B);
  y.q_W_B = (x.q_W_B * ExpQuat<T>(phi)).normalized();
  y.w_B = w_bar;
  y.b_g = x.b_g;
  y.b_a = x.b_a;
  if (noise) {
    y.w_B += noise->template segment<3>(N::kW);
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
    // ∂v'/∂w̄ and ∂p'/∂w̄ (through φ = w̄Δt): ∂(Eᵀx)/∂φ = [Eᵀx]× J_r(φ),
    // ∂(Γ1 a)/∂φ = ½[a]× - ⅙([φ×a]× + [φ]×[a]×), ∂(Γ2 a)/∂φ = -⅙[a]×.
    const M3 A_hat = Hat<T>(a_B);
    const M3 dGamma1a_dphi = T(0.5) * A_hat - (T(1) / T(6)) * (Hat<T>(Vec3<T>(phi.cross(a_B))) + W_phi * A_hat);
    const M3 V_wbar = h * (Hat<T>(v_end) * Jr + h * dGamma1a_dphi);
    const M3 P_wbar = (-h * h * h / T(6)) * R * A_hat;
    if (d_next_d_curr) {
      auto& F = *d_next_d_curr;
      F.setZero();
      const int P = Tangent::kP, V = Tangent::kV, Q = Tangent::kTheta, W = Tangent::kW, BG = Tangent::kBg,
                BA = Tangent::kBa;
      F.template block<3, 3>(P, P) = I;
      F.template block<3, 3>(P, V) = R * (h * I + h * h * Gamma2 * A_v);
      F.template block<3, 3>(P, Q) = -R * Hat<T>(body_step) + h * h * R * Gamma2 * A_theta;
      F.template block<3, 3>(P, W) = P_wbar * Wbar_w + h * h * R * Gamma2 * A_w;
      F.template block<3, 3>(P, BG) = P_wbar * Wbar_bg;
      F.template block<3, 3>(P, BA) = h * h * R * Gamma2 * A_ba;
      F.template block<3, 3>(V, V) = E_T + h * Gamma1 * A_v;
      F.template block<3, 3>(V, Q) = h * E_T * Hat<T>(g_B) + h * Gamma1 * A_theta;
      F.template block<3, 3>(V, W) = V_wbar * Wbar_w + h * Gamma1 * A_w;
      F.template block<3, 3>(V, BG) = V_wbar * Wbar_bg;
      F.template block<3, 3>(V, BA) = h * Gamma1 * A_ba;
      F.template block<3, 3>(Q, Q) = E_T;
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
      G.template block<3, 3>(Tangent::kP, N::kA) = h * h * R * Gamma2;
      G.template block<3, 3>(Tangent::kV, N::kA) = h * Gamma1;
      G.template block<3, 3>(Tangent::kP, N::kW) = n_w_gain * P_wbar;
      G.template block<3, 3>(Tangent::kV, N::kW) = n_w_gain * V_wbar;
      G.template block<3, 3>(Tangent::kTheta, N::kW) = n_w_gain * h * Jr;
      G.template block<3, 3>(Tangent::kW, N::kW) = I;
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
ProcessJacobian ProcessNoiseCovariance(const ProcessModelParams& m, double dt, const ProcessJacobian& G);

/// One prediction step of a state and its tangent covariance:
/// \f$ x \leftarrow f(x, u, \Delta t) \f$, \f$ P \leftarrow F P F^\top + Q \f$ (symmetrised).
/// Returns F, for callers that carry cross terms (the EKF's features, the smoother's
/// predicted feature covariances).
ProcessJacobian PredictStateAndCovariance(const ProcessModelParams& m, VehicleState<double>* x,
                                          Eigen::Matrix<double, Tangent::kDim, Tangent::kDim>* P,
                                          const BodyImu<double>& u, double dt);

}  // namespace vif
