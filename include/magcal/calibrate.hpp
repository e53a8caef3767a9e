#pragma once
/// @file calibrate.hpp
/// @brief The batch calibration verdict: one call from the fit to "passed, or why
/// not" — the fit (calibration_accumulator.hpp), its attitude coverage (coverage.hpp) as
/// checks, the cause of a failed fit, the post-calibration quality checks
/// (quality.hpp) over every calibration sample, and the verdict.
///
/// Flow (what `magcal calibrate` does between reading the log and writing the
/// params file):
///   1. feed every sample to a CalibrationAccumulator (models_needed(config.fit_options()));
///   2. calibrate(accumulator, config, quality_pass): solve, then judge_fit()
///      (solve_and_judge(): again with the reference tilt noise the residuals show);
///   3. write CalibrationVerdict::fit.calibration when CalibrationVerdict::passed().
/// The quality checks need a second pass over the samples with the fitted
/// calibration; the caller runs it, since only it knows where the samples are
/// (a vector, a spool file, a ring buffer): `quality_pass(calibration,
/// local_field_offset_ned_uT)` returns a QualityAccumulator fed with every sample
/// (quality_pass_over() builds one for a vector). calibrate(samples, config) does
/// all of it for samples in memory.
///
/// **Checks, in order** (QualityCheck: name, value, limit, unit, pass, reason code,
/// message):
/// - coverage (CalibrationVerdict::coverage, only when FitOptions::enforce_coverage):
///   `coverage_samples` (code too_few_samples); unless coverage_by_uncertainty,
///   `heading_span`, `pitch_span`, `roll_span` (codes `<name>_too_small`). A pitch or
///   roll span below its threshold still passes when the calibration's own heading σ
///   at tilts up to QualityLimits::heading_sigma_tilt_deg
///   (CalibrationEnvelope::core_sigma_deg) is within heading_sigma_limit_deg() (the
///   heading_sigma check's limit): the data determine the calibration where it is
///   used hand-held. The heading span stays the paper's rule (the turn separates
///   the horizontal hard iron from the field).
/// - the fit's cause, when the fit is not ok: `coverage` (with coverage_by_uncertainty:
///   the predicted σ or the samples refused it) or `fit` (any other status); code
///   to_string(FitResult::status). A refusal by the angle thresholds adds nothing:
///   the span checks already say it.
/// - quality (CalibrationVerdict::quality): evaluate_quality() with the fit's
///   residual RMS and hand-held heading σ (left out when the fit failed for a
///   reason other than coverage).
///
/// Remedies name settings through QualityLimits::setting_name (quality.hpp), never
/// a CLI flag. Frames and units: frames.hpp; µT; degrees. Never throws (the caller's
/// quality pass may); allocates (reports, strings).

#include "magcal/coverage.hpp"
#include "magcal/precompiled.hpp"
#include "magcal/quality.hpp"
#include "magcal/robust_fit.hpp"
#include "magcal/sample.hpp"
#include "magcal/status.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace magcal {

/// Settings of a batch calibration.
template <class Scalar> struct CalibrateConfig {
  /// Fit options: model, coverage thresholds and mode, robust, prior (calibration_accumulator.hpp).
  /// max_predicted_heading_sigma_deg is replaced by limits.max_heading_sigma_deg (fit_options()).
  FitOptions<Scalar> fit{};
  /// Quality limits (quality.hpp), the reference heading σ and the remedy namer;
  /// local_horizontal/vertical_sigma_uT are taken from fit.prior (quality_limits()).
  QualityLimits<Scalar> limits{};

  /// The options the fit runs with: `fit`, with the coverage-by-uncertainty limit set
  /// to limits.max_heading_sigma_deg (one limit for "enough data" and for the check).
  FitOptions<Scalar> fit_options() const {
    FitOptions<Scalar> f = fit;
    f.max_predicted_heading_sigma_deg = limits.max_heading_sigma_deg;
    return f;
  }
  /// The limits the checks run with: `limits`, with the local-field allowance of the
  /// prior when the local field is estimated (fit.prior.enabled and
  /// estimate_local_field), else none (outdoors: the plain limits).
  QualityLimits<Scalar> quality_limits() const {
    QualityLimits<Scalar> l = limits;
    const bool local = fit.prior.enabled && fit.prior.estimate_local_field;
    l.local_horizontal_sigma_uT = local ? fit.prior.local_horizontal_sigma_uT : Scalar(0);
    l.local_vertical_sigma_uT = local ? fit.prior.local_vertical_sigma_uT : Scalar(0);
    return l;
  }
};

/// The tilt envelope of a fit (degrees): the tilt rings of FitOptions::evaluation,
/// the calibration's own heading σ where it is used hand-held, and the largest tilt
/// up to which every ring's σ is within the limit.
struct CalibrationEnvelope {
  std::vector<double> tilt_deg;  ///< tilt of each ring of FitResult::heading_sigma_by_ring_deg (0 = level)
  /// RMS heading σ (1σ) over the attitudes with tilt ≤ core_tilt_deg
  /// (heading_sigma_up_to_tilt_deg(); predicted_heading_sigma_deg without rings).
  double core_sigma_deg{0};
  double core_tilt_deg{0};  ///< largest ring tilt ≤ QualityLimits::heading_sigma_tilt_deg
  /// Largest tilt up to which every ring is within the σ limit (heading_sigma_limit_deg()); -1: not even level.
  double trusted_tilt_deg{-1};
};

/// The envelope of `r` (fitted with evaluation attitudes `ev`): core tilt from
/// `limits`, trusted tilt against `sigma_limit_deg` (heading_sigma_limit_deg()).
template <class Scalar>
CalibrationEnvelope envelope_of(const FitResult<Scalar>& r, const EvaluationAttitudes<Scalar>& ev,
                                const QualityLimits<Scalar>& limits, double sigma_limit_deg) {
  CalibrationEnvelope e;
  const double tilt_limit = static_cast<double>(limits.heading_sigma_tilt_deg);
  const double sigma_limit = sigma_limit_deg;
  bool trusted = true;
  for (std::size_t i = 0; i < r.heading_sigma_by_ring_deg.size(); ++i) {
    const double tilt = static_cast<double>(ev.ring_tilt_deg(static_cast<int>(i)));
    e.tilt_deg.push_back(tilt);
    if (tilt <= tilt_limit + 1e-6) e.core_tilt_deg = tilt;
    trusted = trusted && static_cast<double>(r.heading_sigma_by_ring_deg[i]) <= sigma_limit;
    if (trusted) e.trusted_tilt_deg = tilt;
  }
  e.core_sigma_deg = static_cast<double>(heading_sigma_up_to_tilt_deg(r, ev, limits.heading_sigma_tilt_deg));
  return e;
}

/// Is a non-ok fit explained by coverage (so that the coverage checks say it)?
/// insufficient_coverage always; too_few_samples when coverage_by_uncertainty or
/// when it is the coverage report's own refusal.
template <class Scalar> bool coverage_caused(const FitResult<Scalar>& r, bool by_uncertainty) {
  if (r.status == Status::insufficient_coverage) return true;
  if (r.status == Status::too_few_samples) return by_uncertainty || r.reason == r.coverage.reason;
  return false;
}

namespace detail {
inline std::string fmt_deg0(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.0f°", std::isfinite(v) ? v : 0.0);
  return b;
}
inline std::string fmt_num(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, std::isfinite(v) ? v : 0.0);
  return b;
}
}  // namespace detail

/// Coverage as checks (see the file comment): "coverage_samples" and, unless
/// by_uncertainty, "heading_span", "pitch_span", "roll_span", each with its remedy.
/// @param c the fit's coverage report
/// @param t the thresholds it was judged by
/// @param by_uncertainty FitOptions::coverage_by_uncertainty: the spans are left out
/// @param core_sigma_deg the calibration's hand-held heading σ (°), < 0 if unknown:
///        a short pitch or roll span passes when it is ≤ sigma_limit_deg
/// @param core_tilt_deg the tilt (°) up to which core_sigma_deg holds (for the message)
/// @param sigma_limit_deg the σ limit (heading_sigma_limit_deg(): the heading_sigma check's)
/// @param limits for the setting names of the remedies
template <class Scalar>
QualityReport coverage_checks(const CoverageReport<Scalar>& c, const CoverageThresholds<Scalar>& t,
                              bool by_uncertainty, double core_sigma_deg, double core_tilt_deg,
                              double sigma_limit_deg, const QualityLimits<Scalar>& limits) {
  using detail::fmt_deg0;
  QualityReport q;
  q.add(make_external_check("coverage_samples", static_cast<double>(c.n_samples), static_cast<double>(t.min_samples),
                            CheckBound::minimum, "samples", "too_few_samples",
                            c.samples_ok ? std::to_string(c.n_samples) + " samples"
                                         : std::to_string(c.n_samples) + " samples < " +
                                               std::to_string(t.min_samples) + " required; record longer or lower " +
                                               limits.name_of(QualitySetting::min_samples)));
  if (by_uncertainty) return q;
  const bool rescued = core_sigma_deg >= 0 && core_sigma_deg <= sigma_limit_deg;
  auto span = [&](const char* name, const char* what, double v, double lim, const char* remedy, QualitySetting opt,
                  bool rescuable) {
    const bool ok = v >= lim;
    std::string msg = std::string(what) + " span " + fmt_deg0(v) + (ok ? " ≥ " : " < ") + fmt_deg0(lim) +
                      " required";
    if (!ok && rescued && rescuable) {
      msg = std::string(what) + " span " + fmt_deg0(v) + " < " + fmt_deg0(lim) +
            " (the paper's rule), accepted: the predicted heading uncertainty is " +
            detail::fmt_num("%.2f", core_sigma_deg) + "° ≤ " +
            detail::fmt_num("%.2f", sigma_limit_deg) + "° at tilts up to " + fmt_deg0(core_tilt_deg) +
            " (see the envelope)";
    } else if (!ok) {
      msg += std::string("; ") + remedy + " or lower " + limits.name_of(opt);
    }
    QualityCheck ch = make_external_check(name, v, lim, CheckBound::minimum, "deg", std::string(name) + "_too_small", msg);
    if (!ok && rescued && rescuable) {
      ch.passed = true;
      ch.reason = QualityReason::ok;
    }
    q.add(std::move(ch));
  };
  span("heading_span", "heading", static_cast<double>(c.heading_span_deg), static_cast<double>(t.min_heading_span_deg),
       "turn further", QualitySetting::min_heading_span, false);
  span("pitch_span", "pitch", static_cast<double>(c.pitch_span_deg), static_cast<double>(t.min_pitch_span_deg),
       "tilt the device further up and down", QualitySetting::min_pitch_span, true);
  span("roll_span", "roll", static_cast<double>(c.roll_span_deg), static_cast<double>(t.min_roll_span_deg),
       "tilt the device further left and right", QualitySetting::min_roll_span, true);
  return q;
}

/// The verdict on one calibration fit.
template <class Scalar> struct CalibrationVerdict {
  FitResult<Scalar> fit;          ///< the fit (its calibration is what passed or not)
  CalibrationEnvelope envelope;   ///< its tilt envelope (empty rings without covariance)
  /// Coverage checks and the fit's failure cause (see the file comment).
  QualityReport coverage;
  QualityReport quality;  ///< evaluate_quality() over the quality pass
  QualityStats stats;     ///< the quality pass's statistics
  HeadingBudget budget;   ///< the heading budget of those statistics (quality.hpp)
  /// The reference tilt noise the first fit's residuals showed (solve_and_judge();
  /// all zero when it was stated or not estimated).
  ReferenceTiltEstimate reference_tilt;
  /// The reference tilt σ (°) the fit corrected for: the stated one, or the
  /// estimate when it was significant (then reference_tilt_estimated).
  double reference_tilt_sigma_deg{0};
  bool reference_tilt_estimated{false};  ///< the fit was refitted with reference_tilt.sigma_deg
  /// The refit with the estimate was refused (its plain residual grew beyond the
  /// noise's share): the first fit is kept.
  bool reference_tilt_unstable{false};

  /// Every check passed: the calibration may be used.
  bool passed() const { return coverage.passed() && quality.passed(); }
  /// The fit itself stands: ok, or refused only for a coverage that the coverage
  /// checks accept (a short pitch/roll span rescued by the heading σ).
  bool fit_usable() const {
    return fit.ok() || (fit.status == Status::insufficient_coverage && coverage.passed());
  }
  /// Every check in order: coverage, then quality.
  QualityReport checks() const {
    QualityReport all = coverage;
    for (const QualityCheck& c : quality.checks) all.add(c);
    return all;
  }
  /// Failed checks.
  std::size_t failed_count() const { return coverage.failed_count() + quality.failed_count(); }
  /// Expected per-sample heading error in use (°, 1σ): the calibration's own σ at
  /// hand-held tilts (envelope.core_sigma_deg) with the per-sample terms of its data
  /// (budget.rms_deg(): reference, field, timing, site).
  double expected_heading_accuracy_deg() const { return std::hypot(envelope.core_sigma_deg, budget.rms_deg()); }
};

/// Judges a fit (see the file comment).
/// @param fit the fit, from CalibrationAccumulator::solve() or fit_calibration() with `options`
/// @param options the options it was fitted with (coverage thresholds and mode, evaluation attitudes)
/// @param limits the quality limits (the CLI: CalibrateConfig::quality_limits())
/// @param quality_pass callable `QualityAccumulator<Scalar>(const Calibration<Scalar>&, const
///        Vector3<Scalar>& local_field_offset_ned_uT)`: the calibration samples fed
///        to an accumulator of that calibration and offset (called once)
template <class Scalar, class QualityPass>
CalibrationVerdict<Scalar> judge_fit(FitResult<Scalar> fit, const FitOptions<Scalar>& options,
                                     const QualityLimits<Scalar>& limits, QualityPass&& quality_pass) {
  CalibrationVerdict<Scalar> v;
  v.fit = std::move(fit);
  const FitResult<Scalar>& r = v.fit;
  const QualityAccumulator<Scalar> qacc = quality_pass(r.calibration, r.local_field_offset_ned_uT);
  v.stats = qacc.stats();
  const double sigma_limit = heading_sigma_limit_deg(v.stats, limits);
  v.envelope = envelope_of(r, options.evaluation, limits, sigma_limit);
  const bool by_unc = options.coverage_by_uncertainty;
  if (options.enforce_coverage)
    v.coverage = coverage_checks(r.coverage, options.coverage, by_unc, r.has_covariance ? v.envelope.core_sigma_deg : -1.0,
                                 v.envelope.core_tilt_deg, sigma_limit, limits);
  if (!r.ok()) {
    const std::string code = to_string(r.status);
    if (coverage_caused(r, by_unc)) {
      if (by_unc)
        v.coverage.add(make_external_check("coverage", 0, 1, CheckBound::minimum, "", code,
                                           r.reason + "; record a longer walk with more turning and tilting, or raise " +
                                               limits.name_of(QualitySetting::max_heading_sigma)));
    } else {
      v.coverage.add(make_external_check("fit", 0, 1, CheckBound::minimum, "", code,
                                         "the fit failed: " + r.reason +
                                             "; record a walk with more turning and tilting, or choose a simpler " +
                                             limits.name_of(QualitySetting::fit_kind)));
    }
  }
  FitSummary<Scalar> fs;
  if (r.ok() || coverage_caused(r, by_unc)) {
    fs.residual_rms_uT = std::sqrt(r.residual_rms_uT.squaredNorm() / Scalar(3));
    if (r.has_covariance) fs.heading_sigma_deg = static_cast<Scalar>(v.envelope.core_sigma_deg);
  }
  v.quality = evaluate_quality(qacc, fs, limits);
  v.budget = heading_budget(v.stats, limits);
  v.reference_tilt_sigma_deg = options.prior.enabled ? static_cast<double>(options.prior.reference_tilt_sigma_deg) : 0.0;
  return v;
}

/// Solves and judges (judge_fit()); then, when the prior is on, the reference
/// tilt σ is not stated (0) and CalibrationPrior::estimate_reference_tilt,
/// estimates it from the fit's residuals (quality.hpp estimate_reference_tilt())
/// and, when significant, solves and judges again with it: a noisy reference
/// attitude biases the fit (errors in variables; docs/design/priors.md).
/// @param solve callable `FitResult<Scalar>(const FitOptions<Scalar>&)`: the fit
///        of the calibration samples with those options (called once or twice)
/// @param options the fit options (their prior states or asks for the reference tilt σ)
/// @param limits the quality limits, as for judge_fit()
/// @param quality_pass as for judge_fit() (called once or twice)
template <class Scalar, class Solve, class QualityPass>
CalibrationVerdict<Scalar> solve_and_judge(Solve&& solve, const FitOptions<Scalar>& options,
                                           const QualityLimits<Scalar>& limits, QualityPass&& quality_pass) {
  CalibrationVerdict<Scalar> v = judge_fit(solve(options), options, limits, quality_pass);
  const CalibrationPrior<Scalar>& p = options.prior;
  if (!p.enabled || !p.estimate_reference_tilt || p.reference_tilt_sigma_deg > Scalar(0) || !v.fit_usable()) return v;
  const ReferenceTiltEstimate e = estimate_reference_tilt(v.stats, static_cast<double>(p.reference_heading_sigma_deg));
  v.reference_tilt = e;
  if (!e.significant) return v;
  FitOptions<Scalar> refit = options;
  refit.prior.reference_tilt_sigma_deg = static_cast<Scalar>(e.sigma_deg);
  CalibrationVerdict<Scalar> w = judge_fit(solve(refit), refit, limits, quality_pass);
  // The corrected fit leaves the plain least-squares optimum by removing the noise's
  // bias, so its plain residual (per axis) may grow by at most the noise's share
  // (excess / 3). More means it ran off along a direction the corrected normal
  // equations no longer constrain (the noise claimed all of the data's variation
  // there): keep the first fit.
  const auto ms = [](const FitResult<Scalar>& f) { return static_cast<double>(f.residual_rms_uT.squaredNorm()) / 3.0; };
  if (!w.fit_usable() || !(ms(w.fit) <= ms(v.fit) + e.excess_uT2 / 3.0)) {
    v.reference_tilt_unstable = true;
    return v;
  }
  w.reference_tilt = e;
  w.reference_tilt_estimated = true;
  return w;
}

/// A quality pass over samples in memory, for judge_fit() / calibrate().
/// @param samples the calibration samples (kept by reference: must outlive the pass)
template <class Scalar> auto quality_pass_over(const std::vector<Sample<Scalar>>& samples) {
  return [&samples](const Calibration<Scalar>& cal, const Vector3<Scalar>& offset_ned_uT) {
    QualityAccumulator<Scalar> q(cal, offset_ned_uT);
    for (const Sample<Scalar>& s : samples) q.add(s);
    return q;
  };
}

/// Solves a filled accumulator and judges the fit (streaming: the samples are not kept).
/// @param acc fed with every calibration sample; built with models_needed(config.fit_options())
/// @param config fit options and limits
/// @param quality_pass the second pass over the same samples (see judge_fit())
template <class Scalar, class QualityPass>
CalibrationVerdict<Scalar> calibrate(const CalibrationAccumulator<Scalar>& acc, const CalibrateConfig<Scalar>& config,
                                     QualityPass&& quality_pass) {
  return solve_and_judge([&acc](const FitOptions<Scalar>& fo) { return acc.solve(fo); }, config.fit_options(),
                         config.quality_limits(), quality_pass);
}

/// Fits samples in memory (fit_calibration(): config.fit.robust applies) and
/// judges the fit over the same samples.
/// @param samples calibration samples (mag_raw_uT µT body, q_nb, field_ned_uT µT)
/// @param config fit options and limits
template <class Scalar>
CalibrationVerdict<Scalar> calibrate(const std::vector<Sample<Scalar>>& samples, const CalibrateConfig<Scalar>& config) {
  return solve_and_judge([&samples](const FitOptions<Scalar>& fo) { return fit_calibration(samples, fo); },
                         config.fit_options(), config.quality_limits(), quality_pass_over(samples));
}

/// This header's explicit instances for the scalar S (EXTERN: extern or empty; precompiled.hpp).
#define MAGCAL_CALIBRATE_INSTANCES(EXTERN, S) \
  EXTERN template CalibrationEnvelope envelope_of(const FitResult<S>&, const EvaluationAttitudes<S>&, const QualityLimits<S>&, double); \
  EXTERN template QualityReport coverage_checks(const CoverageReport<S>&, const CoverageThresholds<S>&, bool, double, double, double, const QualityLimits<S>&); \
  EXTERN template CalibrationVerdict<S> calibrate(const std::vector<Sample<S>>&, const CalibrateConfig<S>&);
MAGCAL_EXTERN_INSTANCES(MAGCAL_CALIBRATE_INSTANCES)

}  // namespace magcal
