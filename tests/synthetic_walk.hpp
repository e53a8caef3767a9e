#pragma once
// Small synthetic-walk generator for the solver tests (the full simulator is
// include/magcal/simulate.hpp on another branch). Calgary-like field (F 55.1 µT,
// inclination 72.8°), a random sensor (hard iron 10–60 µT per axis with random sign,
// scale 0.85–1.15, symmetric soft iron ±0.03, non-orthogonality ±1.15°), and a
// hand-dangling walk: heading sweeps back and forth over `turn_deg` while pitch and
// roll swing ±swing_deg like a pendulum. Reference heading noise, tilt noise and
// magnetometer noise are white.
#include "magcal/calibration.hpp"
#include "magcal/heading.hpp"
#include "magcal/sample.hpp"

#include <cmath>
#include <random>
#include <vector>

namespace magcal::test {

/// The true sensor: raw = T · h + b, so the exact calibration is soft_iron = T⁻¹, bias = b.
struct SyntheticSensor {
  Matrix3<double> T{Matrix3<double>::Identity()};
  Vector3<double> b{Vector3<double>::Zero()};
  Calibration<double> truth(FitKind k = FitKind::affine) const { return Calibration<double>{k, T.inverse(), b}; }
};

struct WalkSpec {
  double turn_deg{70};
  double swing_deg{20};
  int n{1500};
  double heading0_deg{30};
  double mag_noise_uT{0.3};
  double heading_noise_deg{1.0};
  double tilt_noise_deg{0.5};
  double pitch_offset_deg{0};
};

inline Vector3<double> calgary_field_ned() {
  const double F = 55.1, I = 72.8 * M_PI / 180, D = 13.5 * M_PI / 180;
  return Vector3<double>(F * std::cos(I) * std::cos(D), F * std::cos(I) * std::sin(D), F * std::sin(I));
}

/// kind: affine = full random sensor; diagonal = scale + bias only; bias = offsets only.
inline SyntheticSensor random_sensor(std::mt19937& rng, FitKind kind = FitKind::affine) {
  std::uniform_real_distribution<double> hard(10, 60), sc(0.85, 1.15), off(-0.03, 0.03), no(-1.15, 1.15), sg(0, 1);
  SyntheticSensor s;
  for (int i = 0; i < 3; ++i) s.b(i) = hard(rng) * (sg(rng) < 0.5 ? -1 : 1);
  if (kind == FitKind::bias) return s;
  Matrix3<double> S = Matrix3<double>::Zero();
  for (int i = 0; i < 3; ++i) S(i, i) = sc(rng);
  if (kind == FitKind::diagonal) { s.T = S; return s; }
  Matrix3<double> Sym = Matrix3<double>::Identity();
  Sym(0, 1) = Sym(1, 0) = off(rng);
  Sym(0, 2) = Sym(2, 0) = off(rng);
  Sym(1, 2) = Sym(2, 1) = off(rng);
  Matrix3<double> N = Matrix3<double>::Identity();  // non-orthogonal axes (lower triangular)
  N(1, 0) = std::sin(no(rng) * M_PI / 180);
  N(2, 0) = std::sin(no(rng) * M_PI / 180);
  N(2, 1) = std::sin(no(rng) * M_PI / 180);
  s.T = S * Sym * N;
  return s;
}

/// True attitude of walk sample i.
inline EulerAngles<double> walk_attitude(const WalkSpec& w, int i) {
  const double t = double(i) / double(w.n);  // 0..1
  const double d2r = M_PI / 180;
  // Heading: out and back twice across the turn; pendulum swing at incommensurate rates.
  const double h = w.heading0_deg + w.turn_deg * 0.5 * (1 - std::cos(2 * M_PI * 2 * t));
  const double p = w.pitch_offset_deg + w.swing_deg * std::sin(2 * M_PI * 17.3 * t);
  const double r = w.swing_deg * std::sin(2 * M_PI * 11.1 * t + 0.7);
  return EulerAngles<double>{h * d2r, p * d2r, r * d2r};
}

/// Generates calibration samples (in Scalar) of a walk with noise.
template <class Scalar>
std::vector<Sample<Scalar>> make_walk(const WalkSpec& w, const SyntheticSensor& sensor, std::mt19937& rng,
                                      const Vector3<double>& field_ned_uT = calgary_field_ned()) {
  std::normal_distribution<double> nm(0, w.mag_noise_uT), nh(0, w.heading_noise_deg * M_PI / 180),
      nt(0, w.tilt_noise_deg * M_PI / 180);
  std::vector<Sample<Scalar>> out;
  out.reserve(static_cast<std::size_t>(w.n));
  for (int i = 0; i < w.n; ++i) {
    const EulerAngles<double> e = walk_attitude(w, i);
    const Vector3<double> h = rotation_ned_to_body(e) * field_ned_uT;
    Vector3<double> raw = sensor.T * h + sensor.b;
    for (int k = 0; k < 3; ++k) raw(k) += w.mag_noise_uT > 0 ? nm(rng) : 0.0;
    EulerAngles<double> er = e;
    if (w.heading_noise_deg > 0) er.heading_rad += nh(rng);
    if (w.tilt_noise_deg > 0) { er.pitch_rad += nt(rng); er.roll_rad += nt(rng); }
    Sample<Scalar> s;
    s.time_s = Scalar(0.02 * i);
    s.mag_raw_uT = raw.cast<Scalar>();
    s.q_nb = quaternion_from_euler(er).cast<Scalar>();
    s.field_ned_uT = field_ned_uT.cast<Scalar>();
    out.push_back(s);
  }
  return out;
}

/// Calibration-only heading error (mean |ψ error|, degrees) on a noise-free
/// validation walk: 8 headings (0°, 45°, ...), each with a ±10° pitch/roll swing.
template <class Scalar>
double validation_heading_error_deg(const Calibration<Scalar>& cal, const SyntheticSensor& sensor,
                                    const Vector3<double>& field_ned_uT = calgary_field_ned()) {
  const Calibration<double> c = cal.template cast<double>();
  const double D = declination_of(field_ned_uT);
  double sum = 0;
  int n = 0;
  for (int k = 0; k < 8; ++k)
    for (int i = 0; i < 50; ++i) {
      const double t = i / 50.0;
      const EulerAngles<double> e{k * M_PI / 4, 10 * M_PI / 180 * std::sin(2 * M_PI * 3 * t),
                                  10 * M_PI / 180 * std::sin(2 * M_PI * 2 * t + 0.5)};
      const Vector3<double> raw = sensor.T * (rotation_ned_to_body(e) * field_ned_uT) + sensor.b;
      sum += std::abs(heading_error(c.apply(raw), quaternion_from_euler(e), D));
      ++n;
    }
  return sum / n * 180 / M_PI;
}

}  // namespace magcal::test
