#pragma once
/// @file online_calibrator.hpp
/// @brief Real-time calibration: fed one sample at a time, it calibrates as soon
/// as the attitude coverage allows, checks every candidate (quality.hpp), keeps the
/// last good calibration until a better one passes, and watches the environment
/// (environment_monitor.hpp) on every sample, recalibrating when it changed.
/// While the heading is trusted, and before its first calibration, it also
/// estimates the magnetometer-to-reference time offset of its input
/// (time_offset.hpp) and reports it once determined.
///
/// Frames and units: frames.hpp (NED; body x fwd, y right, z down); µT; seconds.
/// O(1) memory in the number of samples; never throws (no exceptions in the core).
///
/// Design notes (how it works, defaults and their reasons): docs/design/online_calibrator.md.

#include "magcal/calibrate.hpp"
#include "magcal/calibration.hpp"
#include "magcal/calibration_accumulator.hpp"
#include "magcal/environment_monitor.hpp"
#include "magcal/frames.hpp"
#include "magcal/precompiled.hpp"
#include "magcal/quality.hpp"
#include "magcal/sample.hpp"
#include "magcal/status.hpp"
#include "magcal/time_offset.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace magcal {

/// States of the online calibrator (docs/design/online_calibrator.md).
enum class OnlineState {
  collecting,     ///< no calibration yet
  monitoring,     ///< calibrated, environment ok: heading trusted
  disturbed,      ///< calibrated, deviation now: heading not trusted
  recalibrating,  ///< environment changed for good: collecting a new calibration
};

/// Stable lower-case name ("collecting", "monitoring", "disturbed", "recalibrating").
inline const char* to_string(OnlineState s) {
  switch (s) {
    case OnlineState::collecting: return "collecting";
    case OnlineState::monitoring: return "monitoring";
    case OnlineState::disturbed: return "disturbed";
    case OnlineState::recalibrating: return "recalibrating";
  }
  return "unknown";
}

/// What happened.
enum class OnlineEventKind {
  calibrated,           ///< the first calibration was accepted
  refined,              ///< a better calibration replaced the current one while monitoring
  recalibrated,         ///< a new calibration was accepted after a recalibration request
  rejected,             ///< a candidate failed its checks or was not better
  disturbed,            ///< the monitor reports a deviation now
  environment_changed,  ///< the monitor reports a steady change
  recalibrating,        ///< the change persisted: a new calibration is being collected
  cleared,              ///< the field agrees with the model again
  time_offset,          ///< the time offset of the input was determined (once per calibration, once before the first)
};

/// Stable lower-case name of an event kind (the `event` field of `magcal monitor`).
inline const char* to_string(OnlineEventKind k) {
  switch (k) {
    case OnlineEventKind::calibrated: return "calibrated";
    case OnlineEventKind::refined: return "refined";
    case OnlineEventKind::recalibrated: return "recalibrated";
    case OnlineEventKind::rejected: return "rejected";
    case OnlineEventKind::disturbed: return "disturbed";
    case OnlineEventKind::environment_changed: return "environment_changed";
    case OnlineEventKind::recalibrating: return "recalibrating";
    case OnlineEventKind::cleared: return "cleared";
    case OnlineEventKind::time_offset: return "time_offset";
  }
  return "unknown";
}

namespace detail {
/// Ends a NUL-terminated UTF-8 string that was cut at a byte count on a whole
/// character: drops a trailing incomplete multi-byte sequence ("°", "µ" are two bytes).
inline void drop_partial_utf8_tail(char* s) {
  const std::size_t len = std::strlen(s);
  std::size_t i = len;  // i - 1: the last byte that is not a continuation byte
  while (i > 0 && (static_cast<unsigned char>(s[i - 1]) & 0xC0u) == 0x80u) --i;
  if (i == 0) return;
  const unsigned char lead = static_cast<unsigned char>(s[i - 1]);
  const std::size_t need = lead < 0x80u ? 1 : (lead & 0xE0u) == 0xC0u ? 2 : (lead & 0xF0u) == 0xE0u ? 3 : 4;
  if (len - (i - 1) < need) s[i - 1] = '\0';
}
}  // namespace detail

/// One event. Fixed size (no heap): the reason is a NUL-terminated buffer.
template <class Scalar> struct OnlineEvent {
  static constexpr std::size_t reason_capacity = 1024;  ///< bytes of reason_text, NUL included
  OnlineEventKind kind{OnlineEventKind::calibrated};  ///< what happened
  Scalar time_s{0};  ///< time of the sample that caused it (s)
  OnlineState state{OnlineState::collecting};  ///< the state after the event
  std::array<char, reason_capacity> reason_text{};  ///< plain words (UTF-8), truncated if longer
  /// calibrated/refined/recalibrated: the accepted calibration; rejected: the candidate.
  Calibration<Scalar> calibration{Calibration<Scalar>::identity()};
  bool has_calibration{false};  ///< `calibration` is set (calibrated, refined, recalibrated, rejected)
  Scalar heading_sigma_deg{0};  ///< predicted heading σ of `calibration` (°; 0 if unknown)
  Scalar residual_rms_uT{0};    ///< RMS over axes of the fit residual (µT)
  long samples{0};              ///< samples the fit used
  /// disturbed/environment_changed/recalibrating/cleared: the monitor's event.
  MonitorEvent<Scalar> monitor{};
  bool has_monitor{false};  ///< `monitor` is set (monitor events)
  /// time_offset: δ (s; a reading at t reflects the attitude at t + δ, relative to
  /// the pairing of the samples fed) and its standard error (s).
  Scalar time_offset_s{0};
  Scalar time_offset_stddev_s{0};  ///< see time_offset_s
  bool has_time_offset{false};     ///< time_offset_s is set (time_offset events)

  /// The reason text.
  const char* reason() const { return reason_text.data(); }
};

/// The events of one update (fixed capacity, no heap).
template <class Scalar> struct OnlineEvents {
  static constexpr int capacity = 4;  ///< most events one update can emit
  std::array<OnlineEvent<Scalar>, capacity> events{};  ///< storage; only the first `count` are valid
  int count{0};  ///< number of valid events
  bool empty() const { return count == 0; }  ///< no event in this update
  const OnlineEvent<Scalar>* begin() const { return events.data(); }  ///< first valid event (range-for)
  const OnlineEvent<Scalar>* end() const { return events.data() + count; }  ///< one past the last valid event
};

/// Settings; defaults and their reasons: docs/design/online_calibrator.md.
template <class Scalar> struct OnlineConfig {
  /// Fit options. Defaults: automatic model choice, coverage thresholds of
  /// coverage.hpp (heading 70°, pitch 20°, roll 20°, 20 samples) on the selected samples.
  FitOptions<Scalar> fit{};
  QualityLimits<Scalar> limits{};  ///< quality-check limits every candidate must pass (quality.hpp)
  MonitorConfig<Scalar> monitor{};  ///< environment monitor settings (environment_monitor.hpp)
  Scalar bin_deg{Scalar(15)};            ///< attitude bin width (°); 180 must be a multiple (15 → 6912 bins)
  int max_samples_per_bin{20};           ///< accepted samples per attitude bin
  std::size_t store_capacity{512};       ///< samples kept for checking candidates
  Scalar solve_interval_s{Scalar(2)};    ///< at most one solve per this much sample time (s)
  long min_new_samples{10};              ///< accepted samples needed since the last solve
  /// Accepted samples needed before the first solve of a collection (a fit from a
  /// few seconds passes its own checks but misses orientations not yet seen).
  long min_accepted_samples{200};
  /// Solves in a row that must pass before a first calibration (or a recalibration)
  /// is accepted, each with min_new_samples more samples than the one before; the
  /// last one is accepted. A candidate that passes by a hair on a few seconds of
  /// data and fails once the next seconds arrive was luck, not a calibration (the
  /// short window underestimates the noise a walk through a hall shows). 1: the
  /// first candidate that passes.
  int confirm_solves{2};
  Scalar improvement_ratio{Scalar(0.9)};  ///< σ_new ≤ ratio·σ_cur counts as better
  bool refine{true};                     ///< keep refining while monitoring
  /// Estimate the time offset of the input while the heading is trusted (and on
  /// every sample before the first calibration), and emit a time_offset event when
  /// it is determined (TimeOffsetOptions::max_stddev_s).
  bool estimate_time_offset{true};
  TimeOffsetOptions<Scalar> time_offset{};  ///< its options (time_offset.hpp)
  /// Fixed reference field [N, E, D] (µT) used by update(time, raw, q, heading_valid).
  Vector3<Scalar> field_ned_uT{Vector3<Scalar>::Zero()};
};

/// The online calibrator (docs/design/online_calibrator.md). All allocation happens in the
/// constructor, in solve attempts (at most one per solve_interval_s), in time-offset
/// solves (at most one per TimeOffsetOptions::block_s, each after a quarter more
/// rotation, until determined) and in nothing else. Not thread-safe; one per sensor.
template <class Scalar> class OnlineCalibrator {
 public:
  /// Starts collecting (no calibration).
  /// @param config settings (an invalid monitor config is replaced by its defaults, see EnvironmentMonitor)
  explicit OnlineCalibrator(const OnlineConfig<Scalar>& config = {});

  /// Starts from a known calibration: monitoring right away.
  /// @param config settings, as for the other constructor
  /// @param initial the calibration (calibrated = soft_iron·(raw − bias))
  /// @param initial_heading_sigma_deg its predicted heading σ (°) if known, ≤ 0 if not
  /// @param local_field_offset_ned_uT the local field it was fitted to, minus the
  ///        model (µT, NED; FitResult::local_field_offset_ned_uT): the monitor
  ///        compares the calibrated field with model + offset
  OnlineCalibrator(const OnlineConfig<Scalar>& config, const Calibration<Scalar>& initial,
                   Scalar initial_heading_sigma_deg = Scalar(0),
                   const Vector3<Scalar>& local_field_offset_ned_uT = Vector3<Scalar>::Zero())
      : OnlineCalibrator(config) {
    cal_ = initial;
    if (detail::all_finite(local_field_offset_ned_uT)) offset_ = local_field_offset_ned_uT;
    has_cal_ = true;
    cal_sigma_deg_ = initial_heading_sigma_deg > 0 ? initial_heading_sigma_deg : Scalar(0);
    state_ = OnlineState::monitoring;
    start_time_offset();
  }

  /// Feeds one sample with its own model field (s.field_ned_uT, µT; the caller
  /// evaluates it, e.g. with CachedReferenceField). s.has_reference_heading says
  /// whether the heading of s.q_nb is a reference. Samples with NaN/Inf, a zero
  /// quaternion or a zero model field are ignored (counted in rejected_samples()).
  /// @return the events of this sample (valid until the next update)
  const OnlineEvents<Scalar>& update(const Sample<Scalar>& s);

  /// Feeds one sample with the fixed reference field config().field_ned_uT.
  /// @param time_s sample time (s)
  /// @param mag_raw_uT raw reading, body frame (µT)
  /// @param q_nb reference attitude, body → NED (frames.hpp)
  /// @param heading_valid the heading of q_nb is a reference (else only its tilt is used)
  const OnlineEvents<Scalar>& update(Scalar time_s, const Vector3<Scalar>& mag_raw_uT, const Quaternion<Scalar>& q_nb,
                                     bool heading_valid = true) {
    Sample<Scalar> s;
    s.time_s = time_s;
    s.mag_raw_uT = mag_raw_uT;
    s.q_nb = q_nb;
    s.field_ned_uT = cfg_.field_ned_uT;
    s.has_reference_heading = heading_valid;
    return update(s);
  }

  OnlineState state() const { return state_; }  ///< collecting, monitoring, disturbed or recalibrating
  /// A calibration is available (possibly an old one while recalibrating).
  bool has_calibration() const { return has_cal_; }
  /// The current calibration (identity if none).
  const Calibration<Scalar>& calibration() const { return cal_; }
  /// Predicted heading σ of the current calibration (°; 0 if unknown).
  Scalar heading_sigma_deg() const { return cal_sigma_deg_; }
  /// Expected per-sample heading error (°, 1σ) with the current calibration at
  /// hand-held tilts (up to 20°): its own σ with the per-sample terms (reference,
  /// field, timing, site) of the data it was accepted on
  /// (CalibrationVerdict::expected_heading_accuracy_deg()), or for a calibration
  /// given to the constructor the monitor's MonitorConfig::heading_noise_sigma_deg
  /// (e.g. a params file's envelope.expected_heading_accuracy_deg); 0 when unknown
  /// or without a calibration. What a navigation filter weighs the heading by.
  Scalar expected_heading_sigma_deg() const { return has_cal_ ? monitor_.config().heading_noise_sigma_deg : Scalar(0); }
  /// The magnetometer heading can be trusted now: state monitoring.
  bool heading_trusted() const { return state_ == OnlineState::monitoring; }
  /// The monitor (its state, current deviations).
  const EnvironmentMonitor<Scalar>& monitor() const { return monitor_; }
  const OnlineConfig<Scalar>& config() const { return cfg_; }  ///< the settings in use (after sanitising)
  /// Calibrated reading (body, µT) of a raw one with the current calibration.
  Vector3<Scalar> apply(const Vector3<Scalar>& mag_raw_uT) const { return cal_.apply(mag_raw_uT); }

  long samples() const { return n_; }                  ///< valid samples seen
  long rejected_samples() const { return rejected_; }  ///< invalid samples ignored
  long accepted_samples() const { return accepted_; }  ///< selected into the current fit
  long solve_attempts() const { return solves_; }      ///< candidates solved so far
  long rejected_candidates() const { return rejections_; }  ///< candidates not accepted (emitted or not)
  std::size_t stored_samples() const { return store_.size(); }  ///< samples held for checking candidates (≤ store_capacity)

  /// The time offset of the input, estimated (first order, without re-pairing)
  /// from the samples fed while the heading was trusted since the current
  /// calibration was accepted (calibrated, recalibrated or given; a refinement
  /// keeps the samples), or, before the first calibration, from every sample
  /// with the calibration of the joint fit itself (docs/design/time_offset.md,
  /// "Online estimate"). Relative to the pairing of the samples fed: add any
  /// offset the caller applied. Status invalid_input with estimate_time_offset
  /// off. Solves now (allocates).
  TimeOffsetEstimate<Scalar> time_offset() const {
    if (toff_on_) return toff_.solve();
    TimeOffsetEstimate<Scalar> e;
    e.reason = "not estimated (estimate_time_offset is off)";  // on, the estimate runs from construction
    return e;
  }
  long time_offset_attempts() const { return toff_attempts_; }  ///< time-offset solves by update() so far
  /// The caller changed the pairing of its input (e.g. applied the reported
  /// offset): the estimate starts over, relative to the new pairing, and is
  /// reported again once determined. Before the first calibration the samples
  /// collected so far, paired the old way, are dropped too: the next candidate
  /// sees only the new pairing.
  void restart_time_offset() {
    if (has_cal_) {
      start_time_offset();
    } else {
      restart_collection();
      start_time_offset(true);
    }
  }

 private:
  static OnlineConfig<Scalar> sanitized(OnlineConfig<Scalar> c) {
    const OnlineConfig<Scalar> d{};
    const Scalar nb = Scalar(180) / c.bin_deg;
    if (!std::isfinite(c.bin_deg) || !(c.bin_deg >= Scalar(1)) || !(c.bin_deg <= Scalar(90)) ||
        std::abs(nb - std::round(nb)) > Scalar(1e-3))
      c.bin_deg = d.bin_deg;
    if (c.max_samples_per_bin < 1) c.max_samples_per_bin = 1;
    if (c.max_samples_per_bin > 65535) c.max_samples_per_bin = 65535;
    if (c.store_capacity < 16) c.store_capacity = 16;
    if (!std::isfinite(c.solve_interval_s) || c.solve_interval_s < 0) c.solve_interval_s = d.solve_interval_s;
    if (c.min_new_samples < 1) c.min_new_samples = 1;
    if (c.confirm_solves < 1) c.confirm_solves = 1;
    if (!std::isfinite(c.improvement_ratio) || !(c.improvement_ratio > 0)) c.improvement_ratio = d.improvement_ratio;
    if (!detail::all_finite(c.field_ned_uT)) c.field_ned_uT.setZero();
    if (!std::isfinite(c.time_offset.block_s) || !(c.time_offset.block_s > 0)) c.time_offset.block_s = d.time_offset.block_s;
    if (!std::isfinite(c.time_offset.half_span_s) || !(c.time_offset.half_span_s >= 0))
      c.time_offset.half_span_s = d.time_offset.half_span_s;
    return c;
  }

  // ---- selection --------------------------------------------------------------
  bool select(const Sample<Scalar>& s) {
    const EulerAngles<Scalar> e = euler_from_quaternion(s.q_nb);
    const Scalar w = deg_to_rad(cfg_.bin_deg);
    const auto idx = [](Scalar a, Scalar width, int n) {
      int i = static_cast<int>(std::floor(a / width));
      return i < 0 ? 0 : i >= n ? n - 1 : i;
    };
    const int ih = idx(wrap_two_pi(e.heading_rad), w, nh_);
    const int ip = idx(e.pitch_rad + Scalar(1.57079632679489661923), w, np_);
    const int ir = idx(wrap_two_pi(e.roll_rad), w, nh_);
    std::uint16_t& c = bins_[(static_cast<std::size_t>(ih) * static_cast<std::size_t>(np_) +
                              static_cast<std::size_t>(ip)) * static_cast<std::size_t>(nh_) +
                             static_cast<std::size_t>(ir)];
    if (c >= cfg_.max_samples_per_bin) return false;
    ++c;
    return true;
  }

  void store(const Sample<Scalar>& s) {
    ++stored_seen_;
    if (store_.size() < cfg_.store_capacity) {
      store_.push_back(s);  // capacity reserved: no allocation
      return;
    }
    // Reservoir sampling: each accepted sample is kept with probability capacity/seen.
    rng_ += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = rng_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    const std::uint64_t j = z % stored_seen_;
    if (j < cfg_.store_capacity) store_[static_cast<std::size_t>(j)] = s;
  }

  void restart_collection() {
    acc_ = CalibrationAccumulator<Scalar>(models_needed(cfg_.fit));
    std::fill(bins_.begin(), bins_.end(), std::uint16_t(0));
    store_.clear();
    stored_seen_ = 0;
    accepted_ = 0;
    new_since_solve_ = 0;
    have_last_solve_ = false;
    passed_in_row_ = 0;
  }

  // ---- solving ---------------------------------------------------------------
  bool due(Scalar t) const {
    if (new_since_solve_ < cfg_.min_new_samples || accepted_ < cfg_.min_accepted_samples) return false;
    if (have_last_solve_ && t - last_solve_s_ < cfg_.solve_interval_s) return false;
    const CoverageAccumulator<Scalar>& c = acc_.coverage();
    const CoverageThresholds<Scalar>& th = cfg_.fit.coverage;
    if (!cfg_.fit.enforce_coverage) return acc_.reference_samples() >= th.min_samples;
    if (cfg_.fit.coverage_by_uncertainty) return acc_.reference_samples() >= th.min_samples;
    if (acc_.reference_samples() < th.min_samples) return false;
    // The paper's spans, or — with the prior, whose uncertainty is honest where the
    // data are thin — the heading span alone: the candidate's predicted heading σ
    // (checked in attempt()) then decides.
    if (c.heading_span_deg() < th.min_heading_span_deg) return false;
    return cfg_.fit.prior.enabled || (c.pitch_span_deg() >= th.min_pitch_span_deg && c.roll_span_deg() >= th.min_roll_span_deg);
  }

  static Scalar rms_of(const Vector3<Scalar>& v) { return std::sqrt(v.squaredNorm() / Scalar(3)); }

  void attempt(Scalar t) {
    ++solves_;
    last_solve_s_ = t;
    have_last_solve_ = true;
    new_since_solve_ = 0;
    // The batch verdict (calibrate.hpp) on the stored samples: coverage, the fit's
    // cause, the quality checks.
    const CalibrationVerdict<Scalar> verdict = solve_and_judge(
        [this](const FitOptions<Scalar>& fo) { return acc_.solve(fo); }, cfg_.fit, cfg_.limits,
        [this](const Calibration<Scalar>& cal, const Vector3<Scalar>& offset_ned_uT) {
          QualityAccumulator<Scalar> q(cal, offset_ned_uT);
          for (const Sample<Scalar>& s : store_) q.add(s);
          return q;
        });
    const FitResult<Scalar>& fit = verdict.fit;
    OnlineEvent<Scalar>& ev = next_event(OnlineEventKind::rejected, t);
    // The calibration's own σ where it is used hand-held (quality.hpp heading_sigma).
    const Scalar core_sigma = static_cast<Scalar>(verdict.envelope.core_sigma_deg);
    // A span below the paper's rule is no refusal when that σ is within its limit.
    const bool usable = verdict.fit_usable();
    ev.calibration = fit.calibration;
    ev.has_calibration = usable;
    ev.heading_sigma_deg = core_sigma;
    ev.residual_rms_uT = rms_of(fit.residual_rms_uT);
    ev.samples = fit.n_samples;
    // The failed checks' messages (with their remedies), as the batch verdict gives them.
    std::string why;
    for (const QualityCheck& c : verdict.checks().checks)
      if (!c.passed) why += (why.empty() ? "" : "; ") + c.message;
    if (!usable) {
      passed_in_row_ = 0;
      set_reason(ev, "candidate not usable (%s): %s", to_string(fit.status), why.empty() ? fit.reason.c_str() : why.c_str());
      drop_if_refining();
      return;
    }
    const QualityReport& rep = verdict.quality;
    if (!verdict.passed()) {
      passed_in_row_ = 0;
      set_reason(ev, "%s candidate failed %zu quality check(s): %s", to_string(fit.kind), verdict.failed_count(),
                 why.c_str());
      drop_if_refining();
      return;
    }
    const QualityStats& cand = verdict.stats;
    const char* why_better = nullptr;
    char buf[160];
    const bool fresh = !has_cal_ || state_ == OnlineState::recalibrating;
    if (fresh && ++passed_in_row_ < cfg_.confirm_solves) {
      // Passed once: the next solve, on more samples, must pass too (confirm_solves).
      // Passed, not rejected: no event until the run of passing solves is complete.
      --events_.count;
      return;
    }
    passed_in_row_ = 0;
    if (!has_cal_) {
      why_better = "first calibration";
    } else {
      QualityAccumulator<Scalar> qc(cal_, offset_);
      for (const Sample<Scalar>& s : store_) qc.add(s);
      const QualityReport cur_rep = evaluate_quality(qc, FitSummary<Scalar>{}, cfg_.limits);
      const QualityStats cur = qc.stats();
      if (!cur_rep.passed()) {
        std::snprintf(buf, sizeof buf, "the current calibration fails %zu check(s) on the recent samples",
                      cur_rep.failed_count());
        why_better = buf;
      } else if (cal_sigma_deg_ > 0 && fit.has_covariance && core_sigma <= cfg_.improvement_ratio * cal_sigma_deg_) {
        std::snprintf(buf, sizeof buf, "predicted heading sigma %.2f deg <= %.2f x %.2f deg of the current one",
                      double(core_sigma), double(cfg_.improvement_ratio), double(cal_sigma_deg_));
        why_better = buf;
      } else if (!(cal_sigma_deg_ > 0) && cand.heading_mean_abs_deg < cur.heading_mean_abs_deg) {
        std::snprintf(buf, sizeof buf, "mean heading error %.2f deg < %.2f deg of the current one",
                      cand.heading_mean_abs_deg, cur.heading_mean_abs_deg);
        why_better = buf;
      } else {
        set_reason(ev,
                   "%s candidate passed its checks but is not better than the current calibration "
                   "(predicted heading sigma %.2f deg vs %.2f deg; mean heading error %.2f deg vs %.2f deg)",
                   to_string(fit.kind), double(core_sigma), double(cal_sigma_deg_),
                   cand.heading_mean_abs_deg, cur.heading_mean_abs_deg);
        drop_if_refining();
        return;
      }
    }
    const OnlineState before = state_;
    ev.kind = !has_cal_ ? OnlineEventKind::calibrated
              : before == OnlineState::recalibrating ? OnlineEventKind::recalibrated
                                                     : OnlineEventKind::refined;
    cal_ = fit.calibration;
    offset_ = fit.local_field_offset_ned_uT;
    cal_sigma_deg_ = fit.has_covariance ? core_sigma : Scalar(0);
    has_cal_ = true;
    // The monitor's limits follow the noise this calibration was accepted with
    // (environment_monitor.hpp heading_noise_sigma_deg, field_noise_uT): its data's
    // deviation from the local field, and the deviation its own uncertainty predicts
    // at the attitudes of use (a weak first calibration is not a new environment).
    monitor_.set_calibration_noise(
        static_cast<Scalar>(verdict.expected_heading_accuracy_deg()),
        static_cast<Scalar>(calibration_field_noise_uT(verdict.stats.horizontal_diff_rms_uT,
                                                       verdict.stats.vertical_diff_rms_uT,
                                                       double(fit.predicted_deviation_sigma_uT))));
    set_reason(ev,
               "%s calibration accepted (%s): %ld samples, predicted heading sigma %.2f deg, residual RMS %.2f uT, "
               "mean heading error %.2f deg, p95 %.2f deg; all %zu quality checks passed",
               to_string(fit.kind), why_better, fit.n_samples, double(core_sigma),
               double(ev.residual_rms_uT), cand.heading_mean_abs_deg, cand.heading_p95_deg, rep.checks.size());
    if (before != OnlineState::monitoring && before != OnlineState::disturbed) {
      // collecting or recalibrating: a fresh calibration, a fresh monitor, a fresh
      // time-offset estimate.
      monitor_.reset();
      state_ = OnlineState::monitoring;
      start_time_offset();
    }
    ev.state = state_;
  }

  /// A rejected refinement (state monitoring/disturbed) is only counted, not
  /// emitted: the current calibration stays and nothing changed for the user.
  void drop_if_refining() {
    ++rejections_;
    if (state_ == OnlineState::monitoring || state_ == OnlineState::disturbed) --events_.count;
  }

  // ---- time offset -----------------------------------------------------------
  /// (Re)starts the estimate with the current calibration; or, before any
  /// calibration (precalibration), a first pass (the joint fit of calibration and
  /// offset) on every sample until it solves, then a pass with its calibration
  /// for the block standard error (docs/design/time_offset.md, "Online estimate").
  void start_time_offset(bool precalibration = false) {
    toff_on_ = cfg_.estimate_time_offset;
    if (!toff_on_) return;
    toff_ = precalibration ? TimeOffsetAccumulator<Scalar>(cfg_.time_offset)
                           : TimeOffsetAccumulator<Scalar>(cal_, cfg_.time_offset);
    toff_reported_ = false;
    toff_last_info_ = 0;
    toff_have_last_ = false;
    toff_precal_ = toff_joint_ = precalibration;
  }
  /// Feeds a trusted sample; solves at most once per block_s and only once the
  /// information about δ grew by a quarter since the last solve (a device held
  /// still adds none: no solve, no allocation), until it is determined.
  void feed_time_offset(const Sample<Scalar>& s) {
    toff_.add(s);
    if (toff_reported_ || (toff_have_last_ && s.time_s - toff_last_t_ < cfg_.time_offset.block_s)) return;
    const Scalar info = toff_.information();
    if (toff_.samples() < TimeOffsetAccumulator<Scalar>::unknowns || !(info > Scalar(1.25) * toff_last_info_)) return;
    toff_last_t_ = s.time_s;
    toff_have_last_ = true;
    toff_last_info_ = info;
    ++toff_attempts_;
    const TimeOffsetEstimate<Scalar> e = toff_.solve();
    if (toff_joint_) {  // the first pass solved: its calibration for the second
      if (e.ok() && e.calibration.fit == FitKind::affine) {
        toff_ = TimeOffsetAccumulator<Scalar>(e.calibration, cfg_.time_offset);
        toff_joint_ = false;
        toff_last_info_ = 0;
      }
      return;
    }
    if (!e.determined) return;
    toff_reported_ = true;
    OnlineEvent<Scalar>& ev = next_event(OnlineEventKind::time_offset, s.time_s);
    ev.has_time_offset = true;
    ev.time_offset_s = e.offset_s;
    ev.time_offset_stddev_s = e.stddev_s;
    ev.samples = e.samples;
    char what[128];
    describe_time_offset(e, what, sizeof what);
    const bool negligible = negligible_time_offset(e.offset_s, e.stddev_s);
    set_reason(ev,
               "%s, relative to the attitude paired with each reading (first-order estimate from %ld samples %s, "
               "the field turning at %.0f uT/s RMS in the body frame): %s%+.1f ms%s",
               what, e.samples,
               toff_precal_ ? "before a calibration, with the joint fit's own" : "while the heading was trusted",
               double(e.field_rate_rms_uT_s),
               negligible ? "negligible, " : "pair each reading at t with the attitude at t ",
               double(e.offset_s) * 1000.0, negligible ? " is within 3 sigma or 2 ms" : " to remove it");
  }

  // ---- monitoring ------------------------------------------------------------
  void run_monitor(const Sample<Scalar>& s) {
    MonitorSample<Scalar> m;
    m.time_s = s.time_s;
    m.field_body_uT = cal_.apply(s.mag_raw_uT);
    m.q_nb = s.q_nb;
    m.field_ned_uT = s.field_ned_uT + offset_;  // the local field the calibration was fitted to
    m.heading_valid = s.has_reference_heading;
    const MonitorEvents<Scalar> me = monitor_.update(m);
    for (const MonitorEvent<Scalar>& e : me) on_monitor_event(e, s.time_s);
  }

  void on_monitor_event(const MonitorEvent<Scalar>& e, Scalar t) {
    OnlineEventKind kind;
    if (e.kind == MonitorEventKind::recalibration_requested) {
      kind = OnlineEventKind::recalibrating;
      state_ = OnlineState::recalibrating;
      restart_collection();
    } else if (e.to == MonitorState::ok) {
      kind = OnlineEventKind::cleared;
      if (state_ == OnlineState::recalibrating) restart_collection();  // the old calibration holds again
      state_ = OnlineState::monitoring;
    } else {
      kind = e.to == MonitorState::disturbed ? OnlineEventKind::disturbed : OnlineEventKind::environment_changed;
      if (state_ != OnlineState::recalibrating) state_ = OnlineState::disturbed;
    }
    OnlineEvent<Scalar>& ev = next_event(kind, t);
    ev.monitor = e;
    ev.has_monitor = true;
    ev.state = state_;
    describe_into(ev, e);
  }

  /// The monitor's event in words, into the fixed buffer (no allocation).
  static void describe_into(OnlineEvent<Scalar>& ev, const MonitorEvent<Scalar>& e) {
    const char* words = "";
    switch (e.reason) {
      case MonitorReason::intensity_deviation: words = "the field intensity deviates from the model"; break;
      case MonitorReason::inclination_deviation: words = "the field inclination deviates from the model"; break;
      case MonitorReason::heading_deviation: words = "the magnetometer heading deviates from the reference"; break;
      case MonitorReason::world_offset:
        words = "the field sits steadily at a new level fixed in the world (new place or nearby structure)";
        break;
      case MonitorReason::device_offset:
        words = "the field sits steadily at a new level fixed on the device (new case or magnetised part)";
        break;
      case MonitorReason::persistent_deviation: words = "the field has deviated from the model for several seconds"; break;
      case MonitorReason::deviation_cleared: words = "the field agrees with the model again"; break;
      case MonitorReason::persisted: words = "the changed environment persisted: recalibrating"; break;
    }
    char dev[160];
    if (e.has_heading)
      std::snprintf(dev, sizeof dev, "deviation %.1f uT (intensity %+.1f uT, inclination %+.1f deg, heading %+.1f deg)",
                    double(e.deviation_uT), double(e.intensity_diff_uT), double(e.inclination_diff_deg),
                    double(e.heading_diff_deg));
    else
      std::snprintf(dev, sizeof dev, "deviation %.1f uT (intensity %+.1f uT, inclination %+.1f deg)",
                    double(e.deviation_uT), double(e.intensity_diff_uT), double(e.inclination_diff_deg));
    set_reason(ev, "%s (%s, since t=%.2f s); %s", words, to_string(e.reason), double(e.onset_time_s), dev);
  }

  OnlineEvent<Scalar>& next_event(OnlineEventKind kind, Scalar t) {
    // Capacity 4 ≥ 2 monitor events + 1 solve + 1 time offset per update; the last slot is reused if ever full.
    const int i = events_.count < OnlineEvents<Scalar>::capacity ? events_.count++ : OnlineEvents<Scalar>::capacity - 1;
    OnlineEvent<Scalar>& ev = events_.events[static_cast<std::size_t>(i)];
    ev.kind = kind;
    ev.time_s = t;
    ev.state = state_;
    ev.reason_text[0] = '\0';
    ev.calibration = cal_;
    ev.has_calibration = false;
    ev.heading_sigma_deg = 0;
    ev.residual_rms_uT = 0;
    ev.samples = 0;
    ev.has_monitor = false;
    ev.has_time_offset = false;
    ev.time_offset_s = ev.time_offset_stddev_s = 0;
    return ev;
  }

  template <class... Args> static void set_reason(OnlineEvent<Scalar>& ev, const char* fmt, Args... args) {
    char* buf = ev.reason_text.data();
    const int n = std::snprintf(buf, ev.reason_text.size(), fmt, args...);
    if (n >= 0 && static_cast<std::size_t>(n) >= ev.reason_text.size()) detail::drop_partial_utf8_tail(buf);
  }

  OnlineConfig<Scalar> cfg_;
  EnvironmentMonitor<Scalar> monitor_;
  CalibrationAccumulator<Scalar> acc_{models_needed(cfg_.fit)};
  std::vector<std::uint16_t> bins_;
  int nh_{24}, np_{12};
  std::vector<Sample<Scalar>> store_;
  std::uint64_t stored_seen_{0}, rng_{0x243F6A8885A308D3ull};
  Calibration<Scalar> cal_{Calibration<Scalar>::identity()};
  Vector3<Scalar> offset_{Vector3<Scalar>::Zero()};  // the calibration's local field minus the model (µT, NED)
  bool has_cal_{false};
  Scalar cal_sigma_deg_{0};
  OnlineState state_{OnlineState::collecting};
  OnlineEvents<Scalar> events_{};
  long n_{0}, rejected_{0}, accepted_{0}, new_since_solve_{0}, solves_{0}, rejections_{0};
  Scalar last_solve_s_{0};
  bool have_last_solve_{false};
  TimeOffsetAccumulator<Scalar> toff_{};
  bool toff_on_{false}, toff_reported_{false}, toff_have_last_{false};
  bool toff_precal_{false};  // the estimate runs before any calibration (collecting)
  bool toff_joint_{false};   // ... and is still in its first pass (no calibration of its own yet)
  Scalar toff_last_t_{0}, toff_last_info_{0};
  long toff_attempts_{0};
  int passed_in_row_{0};  // solves in a row that passed while collecting or recalibrating (confirm_solves)
};

template <class Scalar> const OnlineEvents<Scalar>& OnlineCalibrator<Scalar>::update(const Sample<Scalar>& s) {
  events_.count = 0;
  if (!std::isfinite(s.time_s) || !detail::all_finite(s.mag_raw_uT) || !detail::all_finite(s.field_ned_uT) ||
      !detail::all_finite(s.q_nb.coeffs()) || !(s.q_nb.coeffs().squaredNorm() > Scalar(1e-12)) ||
      !(s.field_ned_uT.squaredNorm() > Scalar(0))) {
    ++rejected_;
    return events_;
  }
  ++n_;
  if (has_cal_) run_monitor(s);
  const bool collect = state_ == OnlineState::collecting || state_ == OnlineState::recalibrating ||
                       (cfg_.refine && state_ == OnlineState::monitoring);
  if (collect && select(s)) {
    acc_.add(s);
    ++accepted_;
    ++new_since_solve_;
    store(s);
  }
  if (collect && due(s.time_s)) attempt(s.time_s);
  if (toff_on_ && (state_ == OnlineState::monitoring || (toff_precal_ && state_ == OnlineState::collecting)))
    feed_time_offset(s);
  return events_;
}

template <class Scalar>
OnlineCalibrator<Scalar>::OnlineCalibrator(const OnlineConfig<Scalar>& config) : cfg_(sanitized(config)), monitor_(cfg_.monitor) {
  nh_ = static_cast<int>(std::lround(Scalar(360) / cfg_.bin_deg));
  np_ = static_cast<int>(std::lround(Scalar(180) / cfg_.bin_deg));
  bins_.assign(static_cast<std::size_t>(nh_) * static_cast<std::size_t>(np_) * static_cast<std::size_t>(nh_), 0);
  store_.reserve(cfg_.store_capacity);
  start_time_offset(true);
}

/// This header's explicit instances for the scalar S (EXTERN: extern or empty; precompiled.hpp).
#define MAGCAL_ONLINE_CALIBRATOR_INSTANCES(EXTERN, S) \
  EXTERN template class OnlineCalibrator<S>;
MAGCAL_EXTERN_INSTANCES(MAGCAL_ONLINE_CALIBRATOR_INSTANCES)

}  // namespace magcal
