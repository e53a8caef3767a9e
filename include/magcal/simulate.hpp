#pragma once
/// @file simulate.hpp
/// @brief A deterministic simulator of a walking (or tumbling) magnetometer with
/// an external reference attitude: the data source of magcal's tests, accuracy
/// benchmarks and sample logs.
///
/// Design notes (how it works, defaults and their reasons): docs/design/simulate.md.

#include "magcal/calibration.hpp"
#include "magcal/frames.hpp"
#include "magcal/sample.hpp"
#include "magcal/status.hpp"

#include <Eigen/LU>

#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

namespace magcal {

// ---------------------------------------------------------------------------
// Random numbers
// ---------------------------------------------------------------------------

/// splitmix64 step (Vigna): advances `state` and returns the next output.
/// Used to seed xoshiro256** and to derive independent sub-streams.
inline std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// xoshiro256** 1.0 (Blackman & Vigna) with uniform and normal deviates.
/// Same seed → same sequence on every platform.
class SimRng {
 public:
  /// Seeds the four state words from splitmix64(seed) (never all zero).
  explicit SimRng(std::uint64_t seed = 0) {
    std::uint64_t sm = seed;
    for (auto& w : s_) w = splitmix64(sm);
  }

  /// Next 64 random bits.
  std::uint64_t next_u64() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  /// Uniform deviate in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

  /// Uniform deviate in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  /// +1 or −1 with equal probability.
  double sign() { return (next_u64() >> 63) != 0 ? 1.0 : -1.0; }

  /// Standard normal deviate (Marsaglia polar method; the spare is kept).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = 0, v = 0, s = 0;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }

  /// Normal deviate with standard deviation sigma (mean 0).
  double normal(double sigma) { return sigma * normal(); }

  /// An independent generator for sub-stream `stream` of `seed` (so that the
  /// streams for sensor errors, noise, ... do not shift when one of them draws more).
  static SimRng stream(std::uint64_t seed, std::uint64_t stream_id) {
    std::uint64_t sm = seed ^ (0xD1B54A32D192ED03ULL * (stream_id + 1));
    return SimRng(splitmix64(sm));
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4]{};
  double spare_{0};
  bool has_spare_{false};
};

// ---------------------------------------------------------------------------
// Sensor and reference errors
// ---------------------------------------------------------------------------

/// The magnetometer's errors; docs/design/simulate.md for the model
/// raw = D · h_b + b + n with D = diag(γ) · M · S.
struct SensorErrors {
  Eigen::Vector3d hard_iron_uT{Eigen::Vector3d::Zero()};   ///< b, body frame (µT)
  Eigen::Vector3d scale{Eigen::Vector3d::Ones()};          ///< γ per axis (dimensionless)
  Eigen::Matrix3d soft_iron{Eigen::Matrix3d::Identity()};  ///< S = I + E, symmetric
  Eigen::Matrix3d misalignment{Eigen::Matrix3d::Identity()};  ///< M, rows = unit axis directions
  double noise_uT{0};  ///< σ of the white noise per axis and sample (µT)

  /// D = diag(γ) · M · S: the linear part of raw = D · h_b + b.
  Eigen::Matrix3d distortion() const { return scale.asDiagonal() * misalignment * soft_iron; }

  /// The noise-free raw reading (µT) of a true body-frame field h_b (µT).
  Eigen::Vector3d distort(const Eigen::Vector3d& field_body_uT) const {
    return distortion() * field_body_uT + hard_iron_uT;
  }

  /// The exact inverse as a magcal Calibration: soft_iron = D⁻¹, bias = b;
  /// fit = diagonal when S and M are the identity, else affine.
  Calibration<double> calibration() const {
    const bool diagonal = soft_iron == Eigen::Matrix3d::Identity() &&
                          misalignment == Eigen::Matrix3d::Identity();
    return Calibration<double>{diagonal ? FitKind::diagonal : FitKind::affine,
                               distortion().inverse(), hard_iron_uT};
  }

  /// No errors at all (raw = h_b).
  static SensorErrors ideal() { return SensorErrors{}; }
};

/// The ranges random_sensor_errors() draws from; the defaults are the issue's.
struct SensorErrorRanges {
  double hard_iron_min_uT{10};    ///< |b_i| ≥ this (µT), random sign per axis
  double hard_iron_max_uT{60};    ///< |b_i| < this (µT)
  double scale_min{0.85};         ///< γ_i ≥ this
  double scale_max{1.15};         ///< γ_i < this
  double soft_iron_offdiag_max{0.03};   ///< |E_ij| < this (symmetric off-diagonals)
  double non_orthogonality_max_deg{1.15};  ///< |ρ|, |φ|, |λ| < this (degrees)
  double noise_uT{0.3};           ///< white noise σ (µT), not random
  bool soft_iron{true};           ///< false: S = M = I (the paper's diagonal model holds exactly)
};

/// Draws sensor errors uniformly from `ranges` (see SensorErrorRanges):
/// b_i = ±U(min, max), γ_i = U(scale_min, scale_max), E_ij = U(−e, e),
/// non-orthogonality angles ρ, φ, λ = U(−a, a).
/// Preconditions: min ≤ max in every range.
inline SensorErrors random_sensor_errors(SimRng& rng, const SensorErrorRanges& ranges = {}) {
  SensorErrors e;
  for (int i = 0; i < 3; ++i)
    e.hard_iron_uT(i) = rng.sign() * rng.uniform(ranges.hard_iron_min_uT, ranges.hard_iron_max_uT);
  for (int i = 0; i < 3; ++i) e.scale(i) = rng.uniform(ranges.scale_min, ranges.scale_max);
  // Always draw the soft-iron numbers, so that soft_iron on/off keeps b and γ
  // identical for the same seed.
  const double m = ranges.soft_iron_offdiag_max;
  const double exy = rng.uniform(-m, m), exz = rng.uniform(-m, m), eyz = rng.uniform(-m, m);
  const double a = deg_to_rad(ranges.non_orthogonality_max_deg);
  const double rho = rng.uniform(-a, a), phi = rng.uniform(-a, a), lam = rng.uniform(-a, a);
  if (ranges.soft_iron) {
    e.soft_iron << 1, exy, exz, exy, 1, eyz, exz, eyz, 1;
    const double sp = std::sin(phi), sl = std::sin(lam);
    e.misalignment << 1, 0, 0,                                   //
        std::sin(rho), std::cos(rho), 0,                         //
        sp, sl, std::sqrt(1.0 - sp * sp - sl * sl);
  }
  e.noise_uT = ranges.noise_uT;
  return e;
}

/// Errors of the external reference attitude (GNSS/INS heading, accelerometer tilt).
struct ReferenceErrors {
  double heading_noise_deg{1.0};   ///< σ of white heading noise per sample (degrees)
  double heading_bias_deg{0.0};    ///< constant heading bias (degrees; + = reference clockwise)
  double heading_drift_deg_per_s{0.0};  ///< slow heading bias growth (degrees per second)
  double attitude_noise_deg{0.5};  ///< σ of white tilt noise about each horizontal NED axis (degrees)

  /// No reference errors.
  static ReferenceErrors none() { return ReferenceErrors{0, 0, 0, 0}; }
};

/// The reference attitude reported for a true attitude q_true (body → NED):
///     q_ref = Rz(δψ) · Ry_E(δe) · Rx_N(δn) · q_true,
/// rotations about the NED down, east and north axes (the error is in the
/// local-level frame, so it is well defined at any pitch). δψ = bias + drift·t
/// + N(0, σ_ψ); δn, δe ~ N(0, σ_att). A pure δψ changes the reference heading
/// by exactly δψ and leaves pitch and roll unchanged.
inline Eigen::Quaterniond reference_attitude(const Eigen::Quaterniond& q_true, double time_s,
                                             const ReferenceErrors& err, SimRng& rng) {
  const double dn = deg_to_rad(rng.normal(err.attitude_noise_deg));
  const double de = deg_to_rad(rng.normal(err.attitude_noise_deg));
  const double dpsi = deg_to_rad(err.heading_bias_deg + err.heading_drift_deg_per_s * time_s +
                                 rng.normal(err.heading_noise_deg));
  using AA = Eigen::AngleAxisd;
  const Eigen::Quaterniond tilt(AA(de, Eigen::Vector3d::UnitY()) * AA(dn, Eigen::Vector3d::UnitX()));
  return (Eigen::Quaterniond(AA(dpsi, Eigen::Vector3d::UnitZ())) * tilt * q_true).normalized();
}

// ---------------------------------------------------------------------------
// Trajectories
// ---------------------------------------------------------------------------

/// The motion scenarios (the paper's three, a full tumble, and a validation walk).
enum class Scenario {
  handheld,    ///< hand-held walk in loops of corner turns; tilt changed per loop pair
  dangling,    ///< hand dangling: pitch/roll swing at the arm-swing frequency, one heading turn
  pocket,      ///< trousers pocket: near vertical (pitch 80° ± swing/2), swinging with the leg
  tumble,      ///< all orientations (continuous rotation about three incommensurate axes)
  validation,  ///< walk through 8 headings 45° apart with small tilt (for cross-validation)
};

/// Stable lower-case name of a scenario ("handheld", ...).
inline const char* to_string(Scenario s) {
  switch (s) {
    case Scenario::handheld: return "handheld";
    case Scenario::dangling: return "dangling";
    case Scenario::pocket: return "pocket";
    case Scenario::tumble: return "tumble";
    case Scenario::validation: return "validation";
  }
  return "unknown";
}

/// Parses a scenario name; returns false if unknown.
inline bool parse_scenario(const char* name, Scenario& out) {
  for (Scenario s : {Scenario::handheld, Scenario::dangling, Scenario::pocket, Scenario::tumble,
                     Scenario::validation}) {
    const char* n = to_string(s);
    const char* a = name;
    while (*a && *a == *n) { ++a; ++n; }
    if (*a == '\0' && *n == '\0') { out = s; return true; }
  }
  return false;
}

/// Parameters of a trajectory. `swing_deg` is always the peak-to-peak change
/// of pitch (and of roll), i.e. the span a coverage check sees (the paper's
/// "change pitch and roll by 20°"). Per scenario:
///  - handheld: loops of corner turns of heading_turn_deg (90° = rectangles;
///    4 corners per loop); loop pairs alternate between level and tilted by
///    pitch = roll = swing_deg (with more than two loop pairs the tilt cycles
///    (0,0), (s,s), (s,0), (0,s));
///  - dangling: one smooth turn of heading_turn_deg in the middle of the walk;
///    pitch and roll swing ± swing_deg/2 at the arm-swing frequency
///    (step_hz / 2), roll a quarter period behind;
///  - pocket: one turn as in dangling; pitch = pocket_pitch_deg ± swing_deg/2
///    (through vertical when that exceeds 90°) at the stride frequency
///    (step_hz / 2), roll ± swing_deg/8;
///  - tumble: heading_turn_deg and swing_deg are unused; all orientations;
///  - validation: headings 0, 45, …, 315° (+ initial) held for duration/8
///    each (45° turns taking turn_duration_s); pitch ± swing_deg/2 at the step
///    frequency, roll ± swing_deg/2 at half of it.
/// All walking scenarios add a heading wobble ± heading_wobble_deg at the step
/// frequency (the body's sway).
struct TrajectoryConfig {
  Scenario scenario{Scenario::dangling};  ///< which motion (see the list above)
  double duration_s{60};         ///< length of the log (s), > 0
  double rate_hz{50};            ///< sample rate (Hz), > 0
  double heading_turn_deg{90};   ///< size of the heading turn(s) (degrees)
  double swing_deg{20};          ///< pitch/roll change, peak to peak (degrees), see above
  double step_hz{1.8};           ///< walking step frequency (Hz)
  double initial_heading_deg{0}; ///< heading at t = 0 (degrees from true north)
  double heading_wobble_deg{2};  ///< sway of the heading at the step frequency (degrees)
  double turn_duration_s{3};     ///< time a heading turn takes (s)
  double pocket_pitch_deg{80};   ///< mean pitch in the pocket (degrees)
  int loops{4};                  ///< handheld: number of loops (≥ 1)

  /// Number of samples: floor(duration_s · rate_hz) (at least 1).
  std::size_t sample_count() const {
    const double n = std::floor(duration_s * rate_hz + 1e-9);
    return n < 1 ? std::size_t(1) : static_cast<std::size_t>(n);
  }
};

/// The default trajectory of a scenario (the paper's use cases; swing and turn
/// as in the accuracy anchors, ANCHORS.md): handheld 90° corners, 20° tilt,
/// 4 loops in 120 s; dangling 70° turn, 20° swing (± 10°), 60 s; pocket 70°
/// turn, pitch 80° ± 20° (swing 40°), 60 s; tumble 60 s; validation 8 headings,
/// ± 5° tilt (swing 10°), 80 s.
inline TrajectoryConfig default_trajectory(Scenario s) {
  TrajectoryConfig c;
  c.scenario = s;
  switch (s) {
    case Scenario::handheld: c.duration_s = 120; c.heading_turn_deg = 90; c.swing_deg = 20; c.turn_duration_s = 2; break;
    case Scenario::dangling: c.duration_s = 60; c.heading_turn_deg = 70; c.swing_deg = 20; break;
    case Scenario::pocket: c.duration_s = 60; c.heading_turn_deg = 70; c.swing_deg = 40; break;
    case Scenario::tumble: c.duration_s = 60; c.heading_wobble_deg = 0; break;
    case Scenario::validation: c.duration_s = 80; c.heading_turn_deg = 45; c.swing_deg = 10; c.turn_duration_s = 2; break;
  }
  return c;
}

namespace detail {
/// 0 before t0, 1 after t0 + T, a raised-cosine (C¹) ramp between.
inline double smooth_step(double t, double t0, double T) {
  if (T <= 0) return t >= t0 ? 1.0 : 0.0;
  const double u = (t - t0) / T;
  if (u <= 0) return 0.0;
  if (u >= 1) return 1.0;
  return 0.5 - 0.5 * std::cos(pi<double>() * u);
}
inline Eigen::Quaterniond zyx(double heading_rad, double pitch_rad, double roll_rad) {
  using AA = Eigen::AngleAxisd;
  return Eigen::Quaterniond(AA(heading_rad, Eigen::Vector3d::UnitZ()) *
                            AA(pitch_rad, Eigen::Vector3d::UnitY()) *
                            AA(roll_rad, Eigen::Vector3d::UnitX()));
}
}  // namespace detail

/// The TRUE attitude (body → NED, frames.hpp) of trajectory `c` at time t_s (s).
/// Built as a quaternion product Rz(ψ)·Ry(θ)·Rx(φ) (θ may exceed 90°); see
/// TrajectoryConfig for the meaning of the parameters per scenario.
inline Eigen::Quaterniond true_attitude(const TrajectoryConfig& c, double t_s) {
  const double two_pi = 2.0 * pi<double>();
  const double psi0 = deg_to_rad(c.initial_heading_deg);
  const double turn = deg_to_rad(c.heading_turn_deg);
  const double swing = deg_to_rad(c.swing_deg);  // peak to peak
  const double amp = 0.5 * swing;
  const double wobble = deg_to_rad(c.heading_wobble_deg) * std::sin(two_pi * c.step_hz * t_s);
  const double arm = two_pi * 0.5 * c.step_hz * t_s;  // arm swing / stride phase
  switch (c.scenario) {
    case Scenario::handheld: {
      const int loops = c.loops < 1 ? 1 : c.loops;
      const double loop_s = c.duration_s / loops;
      const double side_s = loop_s / 4.0;
      // Corner turns at the end of every side except the last one of the walk.
      double psi = psi0 + wobble;
      const int corners = 4 * loops - 1;
      for (int k = 1; k <= corners; ++k)
        psi += turn * detail::smooth_step(t_s, k * side_s - 0.5 * c.turn_duration_s, c.turn_duration_s);
      // Tilt per loop pair, changed smoothly around the start of each pair.
      static const double levels[4][2] = {{0, 0}, {1, 1}, {1, 0}, {0, 1}};
      double pitch = 0, roll = 0;
      const int pairs = (loops + 1) / 2;
      for (int p = 1; p < pairs; ++p) {
        const double w = detail::smooth_step(t_s, 2 * p * loop_s - 0.5 * c.turn_duration_s, c.turn_duration_s);
        pitch += w * (levels[p % 4][0] - levels[(p - 1) % 4][0]) * swing;
        roll += w * (levels[p % 4][1] - levels[(p - 1) % 4][1]) * swing;
      }
      return detail::zyx(psi, pitch, roll);
    }
    case Scenario::dangling: {
      const double psi = psi0 + wobble +
                         turn * detail::smooth_step(t_s, 0.5 * (c.duration_s - c.turn_duration_s), c.turn_duration_s);
      const double pitch = amp * std::sin(arm);
      const double roll = amp * std::sin(arm - 0.5 * pi<double>());
      return detail::zyx(psi, pitch, roll);
    }
    case Scenario::pocket: {
      const double psi = psi0 + wobble +
                         turn * detail::smooth_step(t_s, 0.5 * (c.duration_s - c.turn_duration_s), c.turn_duration_s);
      const double pitch = deg_to_rad(c.pocket_pitch_deg) + amp * std::sin(arm);
      const double roll = 0.25 * amp * std::sin(arm + 0.5 * pi<double>());
      // Leg swing is a rotation about the walker's lateral axis: Ry right after Rz.
      return detail::zyx(psi, pitch, roll);
    }
    case Scenario::tumble: {
      // Three full-turn rotations at incommensurate rates; over 60 s each turns
      // several times, so body-frame directions cover the sphere.
      const double scale = 60.0 / (c.duration_s > 0 ? c.duration_s : 60.0);
      const double a = psi0 + two_pi * 0.113 * scale * t_s;
      const double b = two_pi * 0.0719 * scale * t_s;
      const double g = two_pi * 0.1931 * scale * t_s;
      return detail::zyx(a, b, g);
    }
    case Scenario::validation: {
      const double hold_s = c.duration_s / 8.0;
      double psi = psi0 + wobble;
      for (int k = 1; k < 8; ++k)
        psi += deg_to_rad(45.0) * detail::smooth_step(t_s, k * hold_s - 0.5 * c.turn_duration_s, c.turn_duration_s);
      const double step = two_pi * c.step_hz * t_s;
      return detail::zyx(psi, amp * std::sin(step), amp * std::sin(0.5 * step + 1.0));
    }
  }
  return Eigen::Quaterniond::Identity();
}

// ---------------------------------------------------------------------------
// Disturbances
// ---------------------------------------------------------------------------

/// An extra magnetic field, e.g. walking past a car (transient, a few seconds
/// of ~20 µT) or entering an elevator (persistent ~10 µT change). It is added
/// to the true field before the sensor model (it passes through D like the
/// earth field does).
struct Disturbance {
  double t_start_s{0};      ///< when it starts (s)
  double duration_s{0};     ///< how long a transient lasts (s); ignored when persistent
  Eigen::Vector3d field_uT{Eigen::Vector3d::Zero()};  ///< the extra field (µT)
  bool in_body_frame{false};  ///< true: field_uT is body frame (moves with the device); false: NED
  bool persistent{false};   ///< true: active from t_start_s to the end of the log

  /// Whether the disturbance is active at t_s: [t_start, t_start + duration) or [t_start, ∞).
  bool active(double t_s) const {
    return t_s >= t_start_s && (persistent || t_s < t_start_s + duration_s);
  }
};

// ---------------------------------------------------------------------------
// Simulation
// ---------------------------------------------------------------------------

/// Everything simulate() needs besides the earth field and the seed.
struct SimConfig {
  TrajectoryConfig trajectory{};  ///< the motion: scenario, duration, rate, turn, swing
  /// The sensor errors; when empty they are drawn by random_sensor_errors(ranges)
  /// from the seed's sensor stream.
  std::optional<SensorErrors> sensor{};
  SensorErrorRanges ranges{};  ///< ranges the sensor errors are drawn from when `sensor` is empty
  ReferenceErrors reference{};  ///< errors of the reference attitude: heading noise, bias and drift, tilt noise
  std::vector<Disturbance> disturbances{};  ///< extra fields (µT) added to the true field, transient or persistent
};

/// One simulated sample.
struct SimSample {
  double time_s{0};  ///< k / rate_hz (s)
  Eigen::Quaterniond q_true{Eigen::Quaterniond::Identity()};  ///< true attitude, body → NED
  Eigen::Quaterniond q_ref{Eigen::Quaterniond::Identity()};   ///< reference attitude (with ReferenceErrors)
  Eigen::Vector3d field_body_uT{Eigen::Vector3d::Zero()};     ///< true earth field in body: R(q_true)ᵀ · field_ned_uT
  Eigen::Vector3d disturbance_body_uT{Eigen::Vector3d::Zero()};  ///< injected extra field in body (µT)
  Eigen::Vector3d mag_raw_uT{Eigen::Vector3d::Zero()};  ///< raw reading: D·(field + disturbance) + b + n (µT)
};

/// A simulated log with its truth.
struct SimLog {
  SimConfig config{};                      ///< the configuration used
  SensorErrors sensor{};                   ///< the sensor errors used (drawn or given)
  Eigen::Vector3d field_ned_uT{Eigen::Vector3d::Zero()};  ///< the earth field [N, E, D] (µT)
  std::uint64_t seed{0};                   ///< the seed
  std::vector<SimSample> samples{};        ///< the samples, in time order
  Status status{Status::ok};  ///< invalid_input (and no samples) for an unusable configuration
  const char* reason{""};     ///< why, when status is not ok

  /// The calibration that inverts the sensor errors (SensorErrors::calibration()).
  Calibration<double> truth_calibration() const { return sensor.calibration(); }
};

/// Sub-stream ids of simulate() (documented so that tests can reproduce draws).
enum SimStream : std::uint64_t { sim_stream_sensor = 0, sim_stream_noise = 1, sim_stream_reference = 2 };

/// Simulates a log: for each k in [0, trajectory.sample_count()), t = k / rate_hz,
/// q_true = true_attitude(t), field_body = q_true⁻¹ · field_ned_uT, raw =
/// D·(field_body + disturbances) + b + N(0, σ²), q_ref = reference_attitude(q_true, t).
/// @param config trajectory, sensor errors (or their ranges), reference errors and disturbances
/// @param field_ned_uT the earth field [hN, hE, hD] (µT), constant over the walk
/// @param seed every random draw derives from it (docs/design/simulate.md)
/// @return the log; status invalid_input with no samples (and the reason) if
///   duration_s or rate_hz is not finite and positive, the field or any
///   trajectory, reference-error or disturbance number is not finite, or there
///   would be more than 10⁸ samples.
inline SimLog simulate(const SimConfig& config, const Eigen::Vector3d& field_ned_uT, std::uint64_t seed) {
  SimLog log;
  log.config = config;
  log.field_ned_uT = field_ned_uT;
  log.seed = seed;
  const TrajectoryConfig& tc0 = config.trajectory;
  const auto finite = [](double v) { return std::isfinite(v); };
  if (!(finite(tc0.duration_s) && tc0.duration_s > 0 && finite(tc0.rate_hz) && tc0.rate_hz > 0)) {
    log.status = Status::invalid_input;
    log.reason = "duration_s and rate_hz must be finite and > 0";
    return log;
  }
  if (tc0.duration_s * tc0.rate_hz > 1e8) {
    log.status = Status::invalid_input;
    log.reason = "more than 1e8 samples requested";
    return log;
  }
  bool ok = field_ned_uT.allFinite() && finite(tc0.heading_turn_deg) && finite(tc0.swing_deg) &&
            finite(tc0.step_hz) && finite(tc0.initial_heading_deg) && finite(tc0.heading_wobble_deg) &&
            finite(tc0.turn_duration_s) && finite(tc0.pocket_pitch_deg) &&
            finite(config.reference.heading_noise_deg) && finite(config.reference.heading_bias_deg) &&
            finite(config.reference.heading_drift_deg_per_s) && finite(config.reference.attitude_noise_deg);
  for (const Disturbance& d : config.disturbances)
    ok = ok && finite(d.t_start_s) && finite(d.duration_s) && d.field_uT.allFinite();
  if (config.sensor)
    ok = ok && config.sensor->distortion().allFinite() && config.sensor->hard_iron_uT.allFinite() &&
         finite(config.sensor->noise_uT);
  if (!ok) {
    log.status = Status::invalid_input;
    log.reason = "a field, trajectory, sensor, reference-error or disturbance value is not finite";
    return log;
  }
  SimRng sensor_rng = SimRng::stream(seed, sim_stream_sensor);
  SimRng noise_rng = SimRng::stream(seed, sim_stream_noise);
  SimRng ref_rng = SimRng::stream(seed, sim_stream_reference);
  log.sensor = config.sensor ? *config.sensor : random_sensor_errors(sensor_rng, config.ranges);
  const Eigen::Matrix3d D = log.sensor.distortion();
  const TrajectoryConfig& tc = config.trajectory;
  const std::size_t n = tc.sample_count();
  log.samples.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    SimSample& s = log.samples[k];
    s.time_s = static_cast<double>(k) / tc.rate_hz;
    s.q_true = true_attitude(tc, s.time_s).normalized();
    const Eigen::Matrix3d R_bn = s.q_true.toRotationMatrix().transpose();  // NED → body
    s.field_body_uT = R_bn * field_ned_uT;
    for (const Disturbance& d : config.disturbances)
      if (d.active(s.time_s)) s.disturbance_body_uT += d.in_body_frame ? d.field_uT : Eigen::Vector3d(R_bn * d.field_uT);
    Eigen::Vector3d noise;
    for (int i = 0; i < 3; ++i) noise(i) = noise_rng.normal(log.sensor.noise_uT);
    s.mag_raw_uT = D * (s.field_body_uT + s.disturbance_body_uT) + log.sensor.hard_iron_uT + noise;
    s.q_ref = reference_attitude(s.q_true, s.time_s, config.reference, ref_rng);
  }
  return log;
}

/// The log as calibration samples (sample.hpp): mag_raw_uT = raw reading,
/// q_nb = the reference attitude (use_reference_attitude) or the true one,
/// field_ned_uT = the earth field, has_reference_heading = true.
template <class Scalar = double>
std::vector<Sample<Scalar>> to_samples(const SimLog& log, bool use_reference_attitude = true) {
  std::vector<Sample<Scalar>> out(log.samples.size());
  for (std::size_t k = 0; k < out.size(); ++k) {
    const SimSample& s = log.samples[k];
    out[k].time_s = static_cast<Scalar>(s.time_s);
    out[k].mag_raw_uT = s.mag_raw_uT.cast<Scalar>();
    out[k].q_nb = (use_reference_attitude ? s.q_ref : s.q_true).cast<Scalar>();
    out[k].field_ned_uT = log.field_ned_uT.cast<Scalar>();
    out[k].has_reference_heading = true;
  }
  return out;
}

}  // namespace magcal
