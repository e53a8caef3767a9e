#pragma once
// Walks for the environment-monitor benchmark and tests, from simulate.hpp:
// the simulated raw readings (random sensor errors, 0.3 µT noise, reference
// attitude with 1° heading and 0.5° tilt noise) are calibrated with the sensor's
// exact inverse *perturbed* by a residual calibration error (soft iron (I + E),
// E_ij ~ N(0, cal_error) (0.3 % by default), bias + N(0, 0.29 µT) per axis), so that the monitor sees the
// few tenths of a µT of orientation-dependent error that a real calibration
// leaves. simulate.hpp's Disturbance is box-shaped (or persistent); a passing car
// is better modelled as a raised-cosine bump, added here on top.
#include "magcal/environment_monitor.hpp"
#include "magcal/simulate.hpp"

#include <cmath>
#include <vector>

namespace magcal::bench {

/// Calgary (ANCHORS.md): F 55.1 µT, I 72.8°, D 14° → NED (µT).
inline Eigen::Vector3d calgary_field_ned() {
  const double F = 55.1, I = deg_to_rad(72.8), D = deg_to_rad(14.0);
  return Eigen::Vector3d(F * std::cos(I) * std::cos(D), F * std::cos(I) * std::sin(D), F * std::sin(I));
}

/// A raised-cosine (Hann) bump of `field_uT` over [t_start_s, t_start_s + duration_s).
struct Bump {
  double t_start_s{0};
  double duration_s{1};
  Eigen::Vector3d field_uT{Eigen::Vector3d::Zero()};
  bool in_body_frame{false};
  double weight(double t) const {
    const double u = t - t_start_s;
    if (u < 0 || u >= duration_s) return 0;
    return 0.5 * (1 - std::cos(2 * pi<double>() * u / duration_s));
  }
};

struct MonitorWalk {
  Scenario scenario{Scenario::dangling};
  double duration_s{60};
  int loops{0};                 ///< handheld: loops (0: one per 30 s)
  bool heading_valid{true};     ///< feed the reference heading to the monitor
  std::uint64_t seed{1};
  std::vector<Disturbance> disturbances;  ///< simulate.hpp's (box / persistent)
  std::vector<Bump> bumps;                ///< passing-car bumps
  double cal_error{0.003};      ///< σ of the residual soft-iron error entries (0.003: heading error
                                ///< ≈0.5°, within what the affine fit reaches in ANCHORS.md)
};

/// Simulates the walk and returns the monitor's input samples (double).
inline std::vector<MonitorSample<double>> monitor_samples(const MonitorWalk& w) {
  SimConfig cfg;
  cfg.trajectory = default_trajectory(w.scenario);
  cfg.trajectory.duration_s = w.duration_s;
  if (w.scenario == Scenario::handheld)
    cfg.trajectory.loops = w.loops > 0 ? w.loops : static_cast<int>(std::ceil(w.duration_s / 30.0));
  cfg.disturbances = w.disturbances;
  const Eigen::Vector3d m = calgary_field_ned();
  const SimLog log = simulate(cfg, m, w.seed);

  SimRng rng = SimRng::stream(w.seed, 7);
  Calibration<double> cal = log.truth_calibration();
  Eigen::Matrix3d E = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) E(i, j) += rng.normal(w.cal_error);
  cal.soft_iron = (E * cal.soft_iron).eval();
  for (int i = 0; i < 3; ++i) cal.bias_uT(i) += rng.normal(0.5 / std::sqrt(3.0));

  const Eigen::Matrix3d D = log.sensor.distortion();
  std::vector<MonitorSample<double>> out(log.samples.size());
  for (std::size_t k = 0; k < out.size(); ++k) {
    const SimSample& s = log.samples[k];
    Eigen::Vector3d raw = s.mag_raw_uT;
    for (const Bump& b : w.bumps) {
      const double wt = b.weight(s.time_s);
      if (wt == 0) continue;
      const Eigen::Vector3d extra = b.in_body_frame ? b.field_uT : Eigen::Vector3d(s.q_true.conjugate() * b.field_uT);
      raw += D * (wt * extra);
    }
    MonitorSample<double>& o = out[k];
    o.time_s = s.time_s;
    o.field_body_uT = cal.apply(raw);
    o.q_nb = s.q_ref;
    o.field_ned_uT = m;
    o.heading_valid = w.heading_valid;
  }
  return out;
}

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
