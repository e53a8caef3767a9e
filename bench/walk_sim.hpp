#pragma once
// A small walk generator for the environment-monitor benchmark and tests, used
// because the "sim" helper's include/magcal/simulate.hpp was not committed yet
// when this was written; replace with it once it is.
//
// A hand-held device carried at walking pace, 50 Hz: heading follows a slow
// random turn rate plus occasional 90° turns, pitch and roll sway with the gait
// (1.8 Hz, ±4° / ±3°) on a slowly wandering offset. The truth field is the model
// field (Calgary: F 55.1 µT, I 72.8°, D 14°) plus injected disturbances. The
// monitor sees: the calibrated field = truth through a slightly imperfect
// calibration (residual scale/misalignment ±1 %, bias 0.5 µT, so a few tenths
// of a µT of orientation-dependent error) + 0.3 µT white noise per axis; the
// attitude with 0.5° tilt noise and 1° heading noise; the undisturbed model field.
#include "magcal/environment_monitor.hpp"
#include "magcal/frames.hpp"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace magcal::bench {

/// Shape of an injected disturbance.
enum class Shape {
  step,  ///< instantaneous and then constant (persistent if duration is infinite)
  box,   ///< constant for duration_s, then gone
  hann,  ///< raised cosine over duration_s (a passing car: up, peak, down)
};

struct Disturbance {
  double start_s{0};
  double duration_s{std::numeric_limits<double>::infinity()};
  Vector3<double> vec_uT{Vector3<double>::Zero()};  ///< NED (or body if body_fixed)
  bool body_fixed{false};
  Shape shape{Shape::step};

  /// Fraction of vec_uT present at time t.
  double weight(double t) const {
    const double u = t - start_s;
    if (u < 0 || u >= duration_s) return 0;
    if (shape == Shape::hann) return 0.5 * (1 - std::cos(2 * pi<double>() * u / duration_s));
    return 1;
  }
};

struct WalkConfig {
  double rate_hz{50};
  double mag_noise_uT{0.3};
  double tilt_noise_deg{0.5};
  double heading_noise_deg{1.0};
  bool heading_valid{true};
  unsigned seed{1};
};

/// Calgary-like model field (NED, µT).
inline Vector3<double> model_field_ned() {
  const double F = 55.1, I = deg_to_rad(72.8), D = deg_to_rad(14.0);
  return Vector3<double>(F * std::cos(I) * std::cos(D), F * std::cos(I) * std::sin(D), F * std::sin(I));
}

/// Deterministic walk sample stream (call next() repeatedly).
class Walk {
 public:
  explicit Walk(const WalkConfig& c) : c_(c), rng_(c.seed), m_(model_field_ned()) {
    std::uniform_real_distribution<double> u(-180, 180);
    heading_deg_ = u(rng_);
    // Residual calibration error: I + small misalignment/scale, plus a bias.
    std::normal_distribution<double> e(0, 0.01);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) cal_err_(i, j) = (i == j ? 1.0 : 0.0) + e(rng_);
    std::normal_distribution<double> b(0, 0.5 / std::sqrt(3.0));
    bias_err_ = Vector3<double>(b(rng_), b(rng_), b(rng_));
  }

  std::vector<Disturbance> disturbances;

  MonitorSample<double> next() {
    const double dt = 1.0 / c_.rate_hz;
    const double t = static_cast<double>(k_++) * dt;
    // Heading: slow random turn rate and a 90° turn every ~40 s.
    std::normal_distribution<double> n01(0, 1);
    turn_rate_dps_ = 0.995 * turn_rate_dps_ + 0.6 * n01(rng_);
    if (std::fmod(t, 40.0) < dt && t > 0) turn_left_deg_ = (n01(rng_) > 0 ? 90 : -90);
    const double turn = std::abs(turn_left_deg_) > 0 ? std::copysign(std::min(45.0 * dt, std::abs(turn_left_deg_)), turn_left_deg_) : 0;
    turn_left_deg_ -= turn;
    heading_deg_ += turn_rate_dps_ * dt + turn;
    pitch_off_deg_ = 0.999 * pitch_off_deg_ + 0.05 * n01(rng_);
    roll_off_deg_ = 0.999 * roll_off_deg_ + 0.05 * n01(rng_);
    const double w = 2 * pi<double>() * 1.8 * t;
    const double pitch_deg = -10 + pitch_off_deg_ + 4 * std::sin(w);
    const double roll_deg = roll_off_deg_ + 3 * std::sin(0.5 * w + 0.3);
    const Quaternion<double> q_true = quaternion_from_euler(EulerAngles<double>{
        deg_to_rad(heading_deg_), deg_to_rad(pitch_deg), deg_to_rad(roll_deg)});

    Vector3<double> field_ned_true = m_;
    Vector3<double> body_extra = Vector3<double>::Zero();
    for (const Disturbance& d : disturbances) {
      const double wgt = d.weight(t);
      if (wgt == 0) continue;
      if (d.body_fixed) body_extra += wgt * d.vec_uT;
      else field_ned_true += wgt * d.vec_uT;
    }
    Vector3<double> h_body = q_true.conjugate() * field_ned_true + body_extra;
    h_body = cal_err_ * h_body + bias_err_;
    for (int i = 0; i < 3; ++i) h_body(i) += c_.mag_noise_uT * n01(rng_);

    const double tn = deg_to_rad(c_.tilt_noise_deg), hn = deg_to_rad(c_.heading_noise_deg);
    using AA = Eigen::AngleAxis<double>;
    const Quaternion<double> q_meas =
        Quaternion<double>(AA(hn * n01(rng_), Vector3<double>::UnitZ())) * q_true *
        Quaternion<double>(AA(tn * n01(rng_), Vector3<double>::UnitY()) * AA(tn * n01(rng_), Vector3<double>::UnitX()));

    MonitorSample<double> s;
    s.time_s = t;
    s.field_body_uT = h_body;
    s.q_nb = q_meas;
    s.field_ned_uT = m_;
    s.heading_valid = c_.heading_valid;
    return s;
  }

  const Vector3<double>& model() const { return m_; }

 private:
  WalkConfig c_;
  std::mt19937 rng_;
  Vector3<double> m_;
  Matrix3<double> cal_err_;
  Vector3<double> bias_err_;
  long k_{0};
  double heading_deg_{0}, turn_rate_dps_{0}, turn_left_deg_{0}, pitch_off_deg_{0}, roll_off_deg_{0};
};

/// The sample in another scalar type.
template <class S> MonitorSample<S> cast_sample(const MonitorSample<double>& s) {
  MonitorSample<S> o;
  o.time_s = static_cast<S>(s.time_s);
  o.field_body_uT = s.field_body_uT.cast<S>();
  o.q_nb = s.q_nb.cast<S>();
  o.field_ned_uT = s.field_ned_uT.cast<S>();
  o.heading_valid = s.heading_valid;
  return o;
}

}  // namespace magcal::bench
