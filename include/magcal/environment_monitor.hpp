#pragma once
/// @file environment_monitor.hpp
/// @brief Periodic check while running (after a calibration): is the magnetic
/// environment still the one the calibration was made in?
///
/// Frames and units: frames.hpp (NED; body x fwd, y right, z down); µT, seconds,
/// degrees in the reported deviations.
///
/// Design notes (how it works, defaults and their reasons): docs/design/environment_monitor.md.

#include "magcal/frames.hpp"
#include "magcal/heading.hpp"
#include "magcal/precompiled.hpp"
#include "magcal/status.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <string>

namespace magcal {

/// Monitor states, ordered by severity.
enum class MonitorState {
  ok,                   ///< the field agrees with the model
  disturbed,            ///< a deviation now: do not trust the magnetometer heading now
  environment_changed,  ///< the field sits steadily at a new level: recalibrate
};

/// Stable lower-case name of a state ("ok", "disturbed", "environment_changed").
inline const char* to_string(MonitorState s) {
  switch (s) {
    case MonitorState::ok: return "ok";
    case MonitorState::disturbed: return "disturbed";
    case MonitorState::environment_changed: return "environment_changed";
  }
  return "unknown";
}

/// Why an event was emitted.
enum class MonitorReason {
  intensity_deviation,    ///< → disturbed: mostly the total intensity deviates
  inclination_deviation,  ///< → disturbed: mostly the dip deviates
  heading_deviation,      ///< → disturbed: mostly the heading residual deviates
  world_offset,           ///< → environment_changed: a steady offset fixed in NED (place, structure)
  device_offset,          ///< → environment_changed: a steady offset fixed on the device (case, part)
  persistent_deviation,   ///< → environment_changed: a deviation, steady or not, lasted min_recal_duration_s
  deviation_cleared,      ///< → ok: the deviation stayed below the exit limits for clear_s
  persisted,              ///< recalibration requested: the change lasted min_recal_duration_s
};

/// Stable lower-case name of a reason.
inline const char* to_string(MonitorReason r) {
  switch (r) {
    case MonitorReason::intensity_deviation: return "intensity_deviation";
    case MonitorReason::inclination_deviation: return "inclination_deviation";
    case MonitorReason::heading_deviation: return "heading_deviation";
    case MonitorReason::world_offset: return "world_offset";
    case MonitorReason::device_offset: return "device_offset";
    case MonitorReason::persistent_deviation: return "persistent_deviation";
    case MonitorReason::deviation_cleared: return "deviation_cleared";
    case MonitorReason::persisted: return "persisted";
  }
  return "unknown";
}

/// What kind of event.
enum class MonitorEventKind {
  state_changed,            ///< the state went from `from` to `to`
  recalibration_requested,  ///< environment_changed persisted: recalibrate now (from == to)
};

/// Stable lower-case name of an event kind.
inline const char* to_string(MonitorEventKind k) {
  switch (k) {
    case MonitorEventKind::state_changed: return "state_changed";
    case MonitorEventKind::recalibration_requested: return "recalibration_requested";
  }
  return "unknown";
}

/// One event, with the deviations measured over the detection window at its time.
template <class Scalar> struct MonitorEvent {
  MonitorEventKind kind{MonitorEventKind::state_changed};  ///< a state change or a recalibration request
  Scalar time_s{0};              ///< time of the sample that completed the deciding block (s)
  MonitorState from{MonitorState::ok};  ///< state before the event
  MonitorState to{MonitorState::ok};    ///< state after the event
  MonitorReason reason{MonitorReason::deviation_cleared};  ///< which deviation (or its end) caused it
  Scalar onset_time_s{0};        ///< start of the current deviation run (s); = time_s for → ok
  Scalar deviation_uT{0};        ///< |mean e| over the detection window (µT)
  Scalar intensity_diff_uT{0};   ///< mean(|h_cal| − |m|) (µT)
  Scalar inclination_diff_deg{0};  ///< mean(I(h_n) − I(m)) (°)
  Scalar heading_diff_deg{0};    ///< mean heading residual ψ_mag − ψ_ref (°); 0 without heading
  bool has_heading{false};       ///< heading_diff_deg is measured
};

/// Up to two events from one update (a state change and a recalibration request
/// can fall on the same block). Fixed size: no heap allocation.
template <class Scalar> struct MonitorEvents {
  std::array<MonitorEvent<Scalar>, 2> events{};  ///< storage; only the first `count` are valid
  int count{0};  ///< number of valid events (0–2)
  bool empty() const { return count == 0; }  ///< no event in this update
  const MonitorEvent<Scalar>* begin() const { return events.data(); }  ///< first valid event (range-for)
  const MonitorEvent<Scalar>* end() const { return events.data() + count; }  ///< one past the last valid event
};

/// Monitor settings; defaults and their reasons: docs/design/environment_monitor.md.
template <class Scalar> struct MonitorConfig {
  Scalar block_s{Scalar(0.1)};            ///< averaging block (s), in (0, 1]
  Scalar detect_window_s{Scalar(0.3)};    ///< window of the level used for disturbed/clear (s)
  Scalar enter_uT{Scalar(4)};             ///< deviation norm that enters disturbed (µT)
  Scalar exit_uT{Scalar(2.5)};            ///< deviation norm below which it clears (µT), ≤ enter_uT
  Scalar heading_enter_deg{Scalar(6)};    ///< heading residual that enters disturbed (°)
  Scalar heading_exit_deg{Scalar(4)};     ///< heading residual below which it clears (°)
  Scalar clear_s{Scalar(0.5)};            ///< how long below the exit limits before → ok (s)
  Scalar confirm_s{Scalar(1.2)};          ///< steady window for environment_changed (s)
  Scalar steady_tol_uT{Scalar(1.5)};      ///< steadiness: absolute spread allowed (µT)
  Scalar steady_rel{Scalar(0.05)};        ///< steadiness: spread allowed per µT of deviation
  Scalar min_recal_duration_s{Scalar(3)};  ///< shortest deviation that may request recalibration (s)
  /// Stated accuracy of the reference heading (°, 1σ). The heading limits above are
  /// meant for a 1° reference (nominal_reference_heading_sigma_deg); a worse one
  /// multiplies both by reference_heading_sigma_deg / 1° (effective_heading_enter_deg,
  /// effective_heading_exit_deg), keeping them the same multiple of the reference
  /// noise; a better one leaves them as they are.
  Scalar reference_heading_sigma_deg{Scalar(1)};
  /// The reference accuracy the heading limits are meant for (°, 1σ).
  static constexpr double nominal_reference_heading_sigma_deg = 1.0;
  /// Expected per-sample heading error of the calibrated magnetometer against the
  /// reference (°, 1σ; 0: not known). The heading limits are meant for a per-sample
  /// error of nominal_heading_noise_sigma_deg; a larger one (a calibration's
  /// expected_heading_accuracy_deg: its own σ with the reference, field, timing and
  /// site terms of its data, quality.hpp heading_budget()) multiplies both by
  /// heading_noise_sigma_deg / nominal_heading_noise_sigma_deg, so that the noise a
  /// calibration was accepted with does not read as a disturbance. The online
  /// calibrator sets it for each calibration it accepts (set_calibration_noise()).
  Scalar heading_noise_sigma_deg{Scalar(0)};
  /// The per-sample heading error the heading limits are meant for (°, 1σ): a 1°
  /// reference, 0.5° of tilt noise and 0.3 µT of sensor noise at Calgary (ANCHORS.md).
  static constexpr double nominal_heading_noise_sigma_deg = 1.55;
  /// RMS deviation (µT) a correct calibration shows from the local field
  /// (calibration_field_noise_uT(): its data's, with what its own uncertainty
  /// predicts in use; 0: not known). The deviation limits leave room for the
  /// simulator's sensor and calibration errors; a calibration whose own data deviate
  /// more (an indoor site whose field varies along the path, a reading that lags a
  /// fast-turning attitude) multiplies enter_uT, exit_uT and steady_tol_uT by
  /// hypot(1, field_noise_multiple · field_noise_uT / enter_uT) (deviation_scale()).
  /// The online calibrator sets it for each calibration it accepts.
  Scalar field_noise_uT{Scalar(0)};
  /// Multiple of field_noise_uT a correct calibration's deviation stays under: a
  /// Gaussian deviation in 3-D exceeds 2.5× its RMS with probability 3·10⁻⁴.
  static constexpr double field_noise_multiple = 2.5;
};

/// MonitorConfig::field_noise_uT of a calibration: the RMS deviation of its data
/// from the local field (quality.hpp's horizontal_diff_rms_uT, vertical_diff_rms_uT)
/// in quadrature with the deviation its own uncertainty predicts at the attitudes
/// of use (FitResult::predicted_deviation_sigma_uT; 0 if unknown), all µT. A
/// non-finite or negative prediction counts as 0.
template <class Scalar>
Scalar calibration_field_noise_uT(Scalar horizontal_rms_uT, Scalar vertical_rms_uT, Scalar predicted_deviation_uT) {
  const Scalar own = std::isfinite(predicted_deviation_uT) && predicted_deviation_uT > Scalar(0) ? predicted_deviation_uT
                                                                                                 : Scalar(0);
  return std::hypot(std::hypot(horizontal_rms_uT, vertical_rms_uT), own);
}

/// Factor (≥ 1) by which MonitorConfig::field_noise_uT widens the deviation limits
/// (enter_uT, exit_uT, steady_tol_uT): hypot(1, 2.5 · field_noise_uT / enter_uT).
template <class Scalar> Scalar deviation_scale(const MonitorConfig<Scalar>& c) {
  const Scalar r = Scalar(MonitorConfig<Scalar>::field_noise_multiple) * c.field_noise_uT / c.enter_uT;
  return std::sqrt(Scalar(1) + r * r);
}

/// Factor (≥ 1) by which the stated reference heading accuracy, or the expected
/// per-sample heading error (heading_noise_sigma_deg), widens the heading limits:
/// the larger of their ratios to the nominal values.
template <class Scalar> Scalar reference_heading_scale(const MonitorConfig<Scalar>& c) {
  const Scalar f = c.reference_heading_sigma_deg / Scalar(MonitorConfig<Scalar>::nominal_reference_heading_sigma_deg);
  const Scalar g = c.heading_noise_sigma_deg / Scalar(MonitorConfig<Scalar>::nominal_heading_noise_sigma_deg);
  const Scalar m = f > g ? f : g;
  return m > Scalar(1) ? m : Scalar(1);
}
/// heading_enter_deg widened for the reference accuracy and the heading noise (°).
template <class Scalar> Scalar effective_heading_enter_deg(const MonitorConfig<Scalar>& c) {
  return c.heading_enter_deg * reference_heading_scale(c);
}
/// heading_exit_deg widened for the reference accuracy and the heading noise (°).
template <class Scalar> Scalar effective_heading_exit_deg(const MonitorConfig<Scalar>& c) {
  return c.heading_exit_deg * reference_heading_scale(c);
}

/// Checks a configuration. Returns Status::ok, or Status::invalid_input with a
/// reason in `*reason` (if given): non-finite or non-positive values, exit > enter,
/// or a detect/confirm window longer than the ring (64 blocks).
template <class Scalar> Status validate(const MonitorConfig<Scalar>& c, const char** reason = nullptr) {
  auto fail = [&](const char* why) {
    if (reason) *reason = why;
    return Status::invalid_input;
  };
  const Scalar vals[] = {c.block_s, c.detect_window_s, c.enter_uT, c.exit_uT, c.heading_enter_deg,
                         c.heading_exit_deg, c.clear_s, c.confirm_s, c.steady_tol_uT, c.min_recal_duration_s,
                         c.reference_heading_sigma_deg};
  for (Scalar v : vals)
    if (!std::isfinite(v) || !(v > Scalar(0))) return fail("every duration and limit must be finite and > 0");
  if (!std::isfinite(c.steady_rel) || c.steady_rel < Scalar(0)) return fail("steady_rel must be finite and >= 0");
  if (!std::isfinite(c.heading_noise_sigma_deg) || c.heading_noise_sigma_deg < Scalar(0) ||
      !std::isfinite(c.field_noise_uT) || c.field_noise_uT < Scalar(0))
    return fail("heading_noise_sigma_deg and field_noise_uT must be finite and >= 0");
  if (c.block_s > Scalar(1)) return fail("block_s must be at most 1 s");
  if (c.exit_uT > c.enter_uT) return fail("exit_uT must not exceed enter_uT");
  if (c.heading_exit_deg > c.heading_enter_deg) return fail("heading_exit_deg must not exceed heading_enter_deg");
  if (c.detect_window_s / c.block_s > Scalar(64.5) || c.confirm_s / c.block_s > Scalar(64.5))
    return fail("detect_window_s and confirm_s must be at most 64 blocks");
  if (reason) *reason = "";
  return Status::ok;
}

/// One input sample of the monitor.
template <class Scalar> struct MonitorSample {
  Scalar time_s{0};  ///< sample time (s), non-decreasing
  Vector3<Scalar> field_body_uT{Vector3<Scalar>::Zero()};  ///< calibrated field, body frame (µT)
  Quaternion<Scalar> q_nb{Quaternion<Scalar>::Identity()};  ///< attitude body → NED (frames.hpp)
  Vector3<Scalar> field_ned_uT{Vector3<Scalar>::Zero()};   ///< model field [N, E, D] (µT)
  bool heading_valid{false};  ///< the heading of q_nb is a reference heading (GNSS/INS)
};

/// The environment monitor (docs/design/environment_monitor.md). O(1) time and memory per
/// sample, no heap allocation, never throws.
template <class Scalar> class EnvironmentMonitor {
 public:
  static constexpr int ring_capacity = 64;  ///< block means kept

  /// @param config settings; if validate(config) fails, the defaults are used
  ///        instead and config_status() reports why.
  explicit EnvironmentMonitor(const MonitorConfig<Scalar>& config = {});

  /// Status::ok, or invalid_input when the constructor's config was rejected.
  Status config_status() const { return config_status_; }
  /// Why the config was rejected ("" when accepted).
  const char* config_reason() const { return config_reason_; }
  /// The settings in use.
  const MonitorConfig<Scalar>& config() const { return cfg_; }

  /// Feeds one sample; returns the events it caused (usually none). A sample with
  /// NaN/Inf values, a zero model field or a zero quaternion, or a time earlier than
  /// the previous sample, is ignored (counted in rejected()). A gap longer than two
  /// blocks restarts the windows (the state is kept).
  MonitorEvents<Scalar> update(const MonitorSample<Scalar>& s);

  /// The current state.
  MonitorState state() const { return state_; }
  /// True once environment_changed persisted long enough (docs/design/environment_monitor.md);
  /// cleared by reset() or when the state returns to ok.
  bool recalibration_requested() const { return recal_requested_; }
  /// Magnetometer heading trustworthy now: state ok.
  bool heading_trusted() const { return state_ == MonitorState::ok; }
  /// The deviations over the detection window after the last completed block
  /// (an event-shaped snapshot; kind/from/to are the current state).
  const MonitorEvent<Scalar>& current() const { return snapshot_; }
  /// Samples ignored as invalid.
  std::size_t rejected() const { return rejected_; }

  /// Sets MonitorConfig::heading_noise_sigma_deg (°) and field_noise_uT (µT) (≥ 0;
  /// 0: not known) and with them the limits, e.g. for a newly accepted calibration;
  /// the state and the windows are kept. A non-finite or negative value is ignored.
  void set_calibration_noise(Scalar heading_noise_sigma_deg, Scalar field_noise_uT) {
    if (std::isfinite(heading_noise_sigma_deg) && heading_noise_sigma_deg >= Scalar(0))
      cfg_.heading_noise_sigma_deg = heading_noise_sigma_deg;
    if (std::isfinite(field_noise_uT) && field_noise_uT >= Scalar(0)) cfg_.field_noise_uT = field_noise_uT;
    set_limits();
  }

  /// Back to ok with empty windows, e.g. after a recalibration (no event).
  void reset() {
    state_ = MonitorState::ok;
    recal_requested_ = false;
    restart_windows();
    cur_ = Accum{};
    started_ = false;
    snapshot_ = MonitorEvent<Scalar>{};
  }

 private:
  struct Accum {
    Vector3<Scalar> e_ned{Vector3<Scalar>::Zero()}, e_body{Vector3<Scalar>::Zero()};
    Scalar dF{0}, dI_deg{0}, F{0}, H{0}, hs{0}, hc{0};
    int n{0}, n_heading{0};
    Scalar t_last{0};
  };
  struct Block {
    Vector3<Scalar> e_ned{Vector3<Scalar>::Zero()}, e_body{Vector3<Scalar>::Zero()};
    Scalar dF{0}, dI_deg{0}, F{0}, H{0}, hs{0}, hc{0};  // sums (for weighted window means)
    int n{0}, n_heading{0};
  };

  long blocks(Scalar seconds) const {
    long k = static_cast<long>(std::lround(seconds / cfg_.block_s));
    return k < 1 ? 1 : k;
  }

  void restart_windows() {
    ring_size_ = 0;
    ring_head_ = 0;
    run_blocks_ = 0;
    vec_run_blocks_ = 0;
    clear_blocks_ = 0;
  }

  void accumulate(const MonitorSample<Scalar>& s) {
    const Quaternion<Scalar> q = s.q_nb.normalized();
    const Vector3<Scalar>& m = s.field_ned_uT;
    Vector3<Scalar> h_n = q * s.field_body_uT;
    const Scalar Hm = std::hypot(m.x(), m.y());
    const Scalar Hh = std::hypot(h_n.x(), h_n.y());
    if (!s.heading_valid && Hm > Scalar(0)) {
      // Unknown heading: turn the measurement onto the model's magnetic north.
      h_n.x() = Hh * m.x() / Hm;
      h_n.y() = Hh * m.y() / Hm;
    }
    const Vector3<Scalar> e = h_n - m;
    cur_.e_ned += e;
    cur_.e_body += q.conjugate() * e;
    const Scalar F = m.norm();
    cur_.dF += s.field_body_uT.norm() - F;
    cur_.dI_deg += rad_to_deg(inclination_of(h_n) - inclination_of(m));
    cur_.F += F;
    cur_.H += Hm;
    if (s.heading_valid && Hm > Scalar(0)) {
      const Scalar err = heading_error(s.field_body_uT, q, declination_of(m));
      cur_.hs += std::sin(err);
      cur_.hc += std::cos(err);
      ++cur_.n_heading;
    }
    ++cur_.n;
    cur_.t_last = s.time_s;
  }

  const Block& ring_at(long back) const {  // back = 0: newest
    long i = static_cast<long>(ring_head_) - 1 - back;
    while (i < 0) i += ring_capacity;
    return ring_[static_cast<std::size_t>(i)];
  }

  /// Weighted mean deviations of the newest k blocks.
  MonitorEvent<Scalar> window(long k) const {
    MonitorEvent<Scalar> w;
    if (k > ring_size_) k = ring_size_;
    Vector3<Scalar> e = Vector3<Scalar>::Zero();
    Scalar dF = 0, dI = 0, hs = 0, hc = 0;
    int n = 0, nh = 0;
    for (long b = 0; b < k; ++b) {
      const Block& B = ring_at(b);
      e += B.e_ned;
      dF += B.dF;
      dI += B.dI_deg;
      hs += B.hs;
      hc += B.hc;
      n += B.n;
      nh += B.n_heading;
    }
    if (n == 0) return w;
    const Scalar nn = Scalar(n);
    w.deviation_uT = (e / nn).norm();
    w.intensity_diff_uT = dF / nn;
    w.inclination_diff_deg = dI / nn;
    // Needs heading in at least half the window's samples to be meaningful.
    w.has_heading = 2 * nh >= n && nh > 0;
    w.heading_diff_deg = w.has_heading ? rad_to_deg(std::atan2(hs, hc)) : Scalar(0);
    return w;
  }

  /// Steady offset over the newest k blocks in one frame (NED: body == false).
  bool steady(long k, bool body) const {
    Vector3<Scalar> sum = Vector3<Scalar>::Zero();
    int n = 0;
    for (long b = 0; b < k; ++b) {
      const Block& B = ring_at(b);
      sum += body ? B.e_body : B.e_ned;
      n += B.n;
    }
    if (n == 0) return false;
    const Vector3<Scalar> mean = sum / Scalar(n);
    const Scalar level = mean.norm();
    if (!(level > enter_uT_)) return false;
    const Scalar tol = steady_tol_uT_ + cfg_.steady_rel * level;
    for (long b = 0; b < k; ++b) {
      const Block& B = ring_at(b);
      const Vector3<Scalar> bm = (body ? B.e_body : B.e_ned) / Scalar(B.n);
      if ((bm - mean).norm() > tol) return false;
    }
    return true;
  }

  void emit(MonitorEvents<Scalar>& out, MonitorEventKind kind, MonitorState to, MonitorReason reason,
            const MonitorEvent<Scalar>& w, Scalar t) {
    MonitorEvent<Scalar> ev = w;
    ev.kind = kind;
    ev.time_s = t;
    ev.from = state_;
    ev.to = to;
    ev.reason = reason;
    ev.onset_time_s = to == MonitorState::ok ? t : run_onset_s_;
    if (out.count < 2) out.events[static_cast<std::size_t>(out.count++)] = ev;
  }

  void finish_block(MonitorEvents<Scalar>& out) {
    Block B;
    B.e_ned = cur_.e_ned;
    B.e_body = cur_.e_body;
    B.dF = cur_.dF;
    B.dI_deg = cur_.dI_deg;
    B.F = cur_.F;
    B.H = cur_.H;
    B.hs = cur_.hs;
    B.hc = cur_.hc;
    B.n = cur_.n;
    B.n_heading = cur_.n_heading;
    const Scalar t = cur_.t_last;
    cur_ = Accum{};
    ring_[ring_head_] = B;
    ring_head_ = (ring_head_ + 1) % static_cast<std::size_t>(ring_capacity);
    if (ring_size_ < ring_capacity) ++ring_size_;

    // Per-block deviation run (for steadiness and the recalibration duration).
    const Scalar nb = Scalar(B.n);
    const Scalar block_dev = (B.e_ned / nb).norm();
    const bool block_heading = 2 * B.n_heading >= B.n && B.n_heading > 0;
    const Scalar block_psi = block_heading ? std::abs(rad_to_deg(std::atan2(B.hs, B.hc))) : Scalar(0);
    if (block_dev > exit_uT_ || block_psi > heading_exit_deg_) {
      if (run_blocks_ == 0) run_onset_s_ = t - cfg_.block_s;
      ++run_blocks_;
    } else {
      run_blocks_ = 0;
    }
    vec_run_blocks_ = block_dev > exit_uT_ ? vec_run_blocks_ + 1 : 0;

    const MonitorEvent<Scalar> w = window(k_detect_);
    const Scalar psi = std::abs(w.heading_diff_deg);
    const bool over = w.deviation_uT > enter_uT_ || (w.has_heading && psi > heading_enter_deg_);
    const bool under = w.deviation_uT < exit_uT_ && (!w.has_heading || psi < heading_exit_deg_);
    clear_blocks_ = under ? clear_blocks_ + 1 : 0;
    const bool cleared = clear_blocks_ >= k_clear_;

    bool steady_world = false, steady_device = false;
    if (run_blocks_ >= k_confirm_ && ring_size_ >= k_confirm_) {
      steady_world = steady(k_confirm_, false);
      if (!steady_world) steady_device = steady(k_confirm_, true);
    }

    switch (state_) {
      case MonitorState::ok:
      case MonitorState::disturbed:
        if (steady_world || steady_device) {
          emit(out, MonitorEventKind::state_changed, MonitorState::environment_changed,
               steady_world ? MonitorReason::world_offset : MonitorReason::device_offset, w, t);
          state_ = MonitorState::environment_changed;
        } else if (vec_run_blocks_ >= k_recal_ && w.deviation_uT > enter_uT_) {
          // Not steady in any frame (e.g. a device-fixed offset on a swinging device
          // without a reference heading) but present for min_recal_duration_s.
          emit(out, MonitorEventKind::state_changed, MonitorState::environment_changed,
               MonitorReason::persistent_deviation, w, t);
          state_ = MonitorState::environment_changed;
        } else if (state_ == MonitorState::ok && over) {
          emit(out, MonitorEventKind::state_changed, MonitorState::disturbed, dominant(w), w, t);
          state_ = MonitorState::disturbed;
        } else if (state_ == MonitorState::disturbed && cleared) {
          emit(out, MonitorEventKind::state_changed, MonitorState::ok, MonitorReason::deviation_cleared, w, t);
          state_ = MonitorState::ok;
        }
        break;
      case MonitorState::environment_changed:
        if (cleared) {
          emit(out, MonitorEventKind::state_changed, MonitorState::ok, MonitorReason::deviation_cleared, w, t);
          state_ = MonitorState::ok;
          recal_requested_ = false;
        }
        break;
    }
    if (state_ == MonitorState::environment_changed && !recal_requested_ && run_blocks_ >= k_recal_) {
      emit(out, MonitorEventKind::recalibration_requested, MonitorState::environment_changed,
           MonitorReason::persisted, w, t);
      recal_requested_ = true;
    }
    snapshot_ = w;
    snapshot_.time_s = t;
    snapshot_.from = snapshot_.to = state_;
    snapshot_.onset_time_s = run_blocks_ > 0 ? run_onset_s_ : t;
  }

  /// Which quantity dominates a deviation, compared in µT across the field.
  MonitorReason dominant(const MonitorEvent<Scalar>& w) const {
    Scalar F = 0, H = 0;
    int n = 0;
    for (long b = 0; b < k_detect_ && b < ring_size_; ++b) {
      F += ring_at(b).F;
      H += ring_at(b).H;
      n += ring_at(b).n;
    }
    if (n > 0) {
      F /= Scalar(n);
      H /= Scalar(n);
    }
    const Scalar i_uT = std::abs(w.intensity_diff_uT);
    const Scalar d_uT = F * std::abs(deg_to_rad(w.inclination_diff_deg));
    const Scalar h_uT = w.has_heading ? H * std::abs(deg_to_rad(w.heading_diff_deg)) : Scalar(0);
    const bool heading_trip = w.has_heading && std::abs(w.heading_diff_deg) > heading_enter_deg_;
    if ((h_uT >= i_uT && h_uT >= d_uT) || (heading_trip && !(w.deviation_uT > enter_uT_)))
      return MonitorReason::heading_deviation;
    return i_uT >= d_uT ? MonitorReason::intensity_deviation : MonitorReason::inclination_deviation;
  }

  MonitorConfig<Scalar> cfg_{};
  Status config_status_{Status::ok};
  const char* config_reason_{""};
  long k_detect_{3}, k_confirm_{12}, k_clear_{5}, k_recal_{32};
  Scalar heading_enter_deg_{Scalar(6)}, heading_exit_deg_{Scalar(4)};  // widened by the reference accuracy and noise
  Scalar enter_uT_{Scalar(4)}, exit_uT_{Scalar(2.5)}, steady_tol_uT_{Scalar(1.5)};  // widened by field_noise_uT
  void set_limits() {
    heading_enter_deg_ = effective_heading_enter_deg(cfg_);
    heading_exit_deg_ = effective_heading_exit_deg(cfg_);
    const Scalar f = deviation_scale(cfg_);
    enter_uT_ = cfg_.enter_uT * f;
    exit_uT_ = cfg_.exit_uT * f;
    steady_tol_uT_ = cfg_.steady_tol_uT * f;
  }

  bool started_{false};
  Scalar t0_{0}, last_time_{0};
  long block_index_{0};
  Accum cur_{};
  std::array<Block, ring_capacity> ring_{};
  std::size_t ring_head_{0};
  long ring_size_{0};
  long run_blocks_{0};      // consecutive blocks deviating (vector or heading)
  long vec_run_blocks_{0};  // consecutive blocks whose vector deviation exceeds exit_uT
  Scalar run_onset_s_{0};
  long clear_blocks_{0};

  MonitorState state_{MonitorState::ok};
  bool recal_requested_{false};
  MonitorEvent<Scalar> snapshot_{};
  std::size_t rejected_{0};
};

template <class Scalar> MonitorEvents<Scalar> EnvironmentMonitor<Scalar>::update(const MonitorSample<Scalar>& s) {
  MonitorEvents<Scalar> out;
  if (!std::isfinite(s.time_s) || !detail::all_finite(s.field_body_uT) || !detail::all_finite(s.field_ned_uT) ||
      !detail::all_finite(s.q_nb.coeffs()) || s.q_nb.coeffs().squaredNorm() == Scalar(0) ||
      s.field_ned_uT.squaredNorm() == Scalar(0) || (started_ && s.time_s < last_time_)) {
    ++rejected_;
    return out;
  }
  if (!started_) {
    started_ = true;
    t0_ = s.time_s;
    block_index_ = 0;
  }
  // Block index in double, with 1e-4 of a block of slack so that a sample at a
  // nominal boundary (k · block_s, rounded) opens the new block in float and double alike.
  const long idx = static_cast<long>(
      std::floor(static_cast<double>(s.time_s - t0_) / static_cast<double>(cfg_.block_s) + 1e-4));
  if (idx != block_index_) {
    if (cur_.n > 0) finish_block(out);
    if (idx > block_index_ + 2) restart_windows();
    block_index_ = idx;
  }
  last_time_ = s.time_s;
  accumulate(s);
  return out;
}

template <class Scalar> EnvironmentMonitor<Scalar>::EnvironmentMonitor(const MonitorConfig<Scalar>& config) {
  const char* why = "";
  config_status_ = validate(config, &why);
  config_reason_ = why;
  cfg_ = config_status_ == Status::ok ? config : MonitorConfig<Scalar>{};
  k_detect_ = blocks(cfg_.detect_window_s);
  k_confirm_ = blocks(cfg_.confirm_s);
  k_clear_ = blocks(cfg_.clear_s);
  k_recal_ = static_cast<long>(std::ceil(cfg_.min_recal_duration_s / cfg_.block_s - Scalar(1e-3))) + 2;
  set_limits();
}

/// An event in plain words, e.g. "t=12.3 s: ok -> environment_changed (world_offset):
/// the field sits steadily 10.1 µT off the model since t=10.0 s (intensity +9.8 µT,
/// inclination -0.3°, heading +1.2°); recalibrate". Allocates (call it on events, not per sample).
template <class Scalar> std::string describe(const MonitorEvent<Scalar>& ev) {
  char dev[160];
  if (ev.has_heading) {
    std::snprintf(dev, sizeof dev, "deviation %.1f µT: intensity %+.1f µT, inclination %+.1f°, heading %+.1f°",
                  static_cast<double>(ev.deviation_uT), static_cast<double>(ev.intensity_diff_uT),
                  static_cast<double>(ev.inclination_diff_deg), static_cast<double>(ev.heading_diff_deg));
  } else {
    std::snprintf(dev, sizeof dev, "deviation %.1f µT: intensity %+.1f µT, inclination %+.1f°, heading not checked",
                  static_cast<double>(ev.deviation_uT), static_cast<double>(ev.intensity_diff_uT),
                  static_cast<double>(ev.inclination_diff_deg));
  }
  const char* words = "";
  switch (ev.reason) {
    case MonitorReason::intensity_deviation:
      words = "the field intensity deviates from the model; do not trust the magnetometer heading now";
      break;
    case MonitorReason::inclination_deviation:
      words = "the field inclination deviates from the model; do not trust the magnetometer heading now";
      break;
    case MonitorReason::heading_deviation:
      words = "the magnetometer heading deviates from the reference; do not trust it now";
      break;
    case MonitorReason::world_offset:
      words = "the field sits steadily at a new level fixed in the world (new place or nearby structure); "
              "recalibrate if it stays";
      break;
    case MonitorReason::device_offset:
      words = "the field sits steadily at a new level fixed on the device (new case or magnetised part); "
              "recalibrate if it stays";
      break;
    case MonitorReason::persistent_deviation:
      words = "the field has deviated from the model without a break for several seconds; recalibrate if it stays";
      break;
    case MonitorReason::deviation_cleared: words = "the field agrees with the model again"; break;
    case MonitorReason::persisted:
      words = "the changed environment persisted; recalibrate now";
      break;
  }
  char buf[512];
  std::snprintf(buf, sizeof buf, "t=%.2f s: %s -> %s (%s, since t=%.2f s): %s; %s", static_cast<double>(ev.time_s),
                to_string(ev.from), to_string(ev.to), to_string(ev.reason), static_cast<double>(ev.onset_time_s),
                words, dev);
  return std::string(buf);
}

/// This header's explicit instances for the scalar S (EXTERN: extern or empty; precompiled.hpp).
#define MAGCAL_ENVIRONMENT_MONITOR_INSTANCES(EXTERN, S) \
  EXTERN template class EnvironmentMonitor<S>;
MAGCAL_EXTERN_INSTANCES(MAGCAL_ENVIRONMENT_MONITOR_INSTANCES)

}  // namespace magcal
