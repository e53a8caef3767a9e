#pragma once
/// @file robust_fit.hpp
/// @brief The batch calibration fit of a whole log (fit_calibration): the streaming
/// accumulator fed in order, optionally with Huber IRLS and a hard cut-off
/// (robust_statistics.hpp) that keep bursts and outliers out of the fit.

#include "magcal/calibration_accumulator.hpp"
#include "magcal/precompiled.hpp"
#include "magcal/robust_statistics.hpp"
#include "magcal/small_dense.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace magcal {

namespace detail {
/// Per-sample residual (3 components, µT) of a fitted calibration: reference-aided
/// kinds h − cal(h'); sphere/ellipsoid |cal(h')| − |F| in the first component.
/// `local_offset_ned` (µT): the fit's local field minus the model (MAP fits).
template <class Scalar>
Vector3<Scalar> sample_residual(const Calibration<Scalar>& cal, const Sample<Scalar>& s,
                                const Vector3<Scalar>& local_offset_ned = Vector3<Scalar>::Zero()) {
  const Vector3<Scalar> c = cal.apply(s.mag_raw_uT);
  if (cal.fit == FitKind::sphere || cal.fit == FitKind::ellipsoid)
    return Vector3<Scalar>(c.norm() - s.field_ned_uT.norm(), Scalar(0), Scalar(0));
  return s.q_nb.normalized().conjugate() * Vector3<Scalar>(s.field_ned_uT + local_offset_ned) - c;
}
}  // namespace detail

namespace detail {
/// Robust raw-noise σ (µT, mean over axes of the variance): 1.4826·MAD/√6 of the
/// second differences of consecutive raw readings, and of the same with the
/// reference motion removed (Δ²h' − soft_iron⁻¹ Δ²h); per axis the smaller.
template <class Scalar>
Scalar robust_mag_noise_uT(const std::vector<Sample<Scalar>>& samples, const Calibration<Scalar>& cal) {
  if (samples.size() < 3) return Scalar(0);
  Matrix3<Scalar> T;
  detail::inverse3(cal.soft_iron.data(), T.data());
  const bool comp = all_finite(T);
  Scalar var = 0;
  for (int ax = 0; ax < 3; ++ax) {
    std::vector<Scalar> a, b;
    a.reserve(samples.size());
    b.reserve(samples.size());
    for (std::size_t i = 2; i < samples.size(); ++i) {
      const Vector3<Scalar> d2 = samples[i].mag_raw_uT - Scalar(2) * samples[i - 1].mag_raw_uT + samples[i - 2].mag_raw_uT;
      if (!all_finite(d2)) continue;
      a.push_back(d2(ax));
      if (comp && samples[i].has_reference_heading && samples[i - 1].has_reference_heading &&
          samples[i - 2].has_reference_heading) {
        const Vector3<Scalar> e2 = samples[i].field_body_uT() - Scalar(2) * samples[i - 1].field_body_uT() + samples[i - 2].field_body_uT();
        b.push_back(d2(ax) - (T * e2)(ax));
      }
    }
    Scalar s = robust_sigma_mad(a);
    if (!b.empty()) s = std::min(s, robust_sigma_mad(b));
    var += s * s / Scalar(6) / Scalar(3);
  }
  return std::sqrt(var);
}
}  // namespace detail

namespace detail {

/// A fit status after which a re-weighted solve cannot be used (coverage
/// failures can: the calibration is still filled).
inline bool unusable_fit(Status s) {
  return s == Status::invalid_input || s == Status::too_few_samples || s == Status::rank_deficient ||
         s == Status::check_failed;
}

/// Weighted solve of `samples` with options `o` and per-sample weights `w`
/// (same size; weight 0 drops the sample), in the normalisation of `norm`.
template <class Scalar>
FitResult<Scalar> weighted_solve(const std::vector<Sample<Scalar>>& samples, const CalibrationAccumulator<Scalar>& norm,
                                 const FitOptions<Scalar>& o, const std::vector<Scalar>& w) {
  CalibrationAccumulator<Scalar> a(models_needed(o));
  a.set_normalization(norm.offset(), norm.scale());
  for (std::size_t i = 0; i < samples.size(); ++i) a.add(samples[i], w[i]);
  return a.solve(o);
}

/// Residual scale of `cal` on `samples`: mean over the residual components
/// (reference-aided: 3 body axes; sphere/ellipsoid: the radial one) of the squared
/// 1.4826·MAD σ (µT²). Smaller = the bulk of the samples is fitted more tightly.
template <class Scalar>
Scalar residual_scale2_uT2(const std::vector<Sample<Scalar>>& samples, const Calibration<Scalar>& cal,
                           const Vector3<Scalar>& local_offset_ned = Vector3<Scalar>::Zero()) {
  const bool radial = cal.fit == FitKind::sphere || cal.fit == FitKind::ellipsoid;
  const int K = radial ? 1 : 3;
  Scalar s2 = 0;
  std::vector<Scalar> col(samples.size());
  for (int k = 0; k < K; ++k) {
    for (std::size_t i = 0; i < samples.size(); ++i) col[i] = sample_residual(cal, samples[i], local_offset_ned)(k);
    const Scalar s = robust_sigma_mad(col);
    s2 += s * s / Scalar(K);
  }
  return s2;
}

/// One robust IRLS run of a fixed model.
template <class Scalar> struct RobustRun {
  FitResult<Scalar> fit;       ///< the last usable weighted solve
  std::vector<Scalar> w;       ///< the weights of that solve
  Scalar scale2_uT2{0};        ///< residual_scale2_uT2 of fit.calibration
  int iterations{0};           ///< re-weighted solves done
  bool converged{false};       ///< the weights settled (with the hard cut-off)
};

/// Huber IRLS of the model o2.kind (fixed) from the fit `start` (solved with the
/// weights `w0`): per sample the residual vector of the current fit (µT),
/// standardised per component by 1.4826·MAD, e_i = sqrt(mean_k (r_ik/σ_k)²),
/// weight min(1, k/e_i); re-fit until the weights change by < tolerance (phase 1),
/// then the same with weight 0 beyond huber.reject σ until settled again (phase 2;
/// phase2_only: from the first iteration). The raw-noise σ of the
/// errors-in-variables correction is re-estimated robustly each iteration.
template <class Scalar>
RobustRun<Scalar> robust_irls(const std::vector<Sample<Scalar>>& samples, const CalibrationAccumulator<Scalar>& norm,
                              const FitOptions<Scalar>& opt, FitOptions<Scalar> o2, const FitResult<Scalar>& start,
                              std::vector<Scalar> w0, bool phase2_only) {
  RobustRun<Scalar> run;
  run.fit = start;
  run.w = std::move(w0);
  const bool estimate_noise = opt.errors_in_variables && opt.mag_noise_uT < 0;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 3> res(static_cast<Eigen::Index>(samples.size()), 3);
  std::vector<Scalar> wn;
  bool phase2 = phase2_only || !(opt.huber.reject > 0);
  for (int it = 0; it < opt.huber.max_iterations; ++it) {
    if (!phase2 && it >= opt.huber.max_iterations / 2) phase2 = true;
    const Calibration<Scalar>& cal = run.fit.calibration;
    for (std::size_t i = 0; i < samples.size(); ++i)
      res.row(static_cast<Eigen::Index>(i)) =
          sample_residual(cal, samples[i], run.fit.local_field_offset_ned_uT).transpose();
    std::vector<Scalar> e;
    if (cal.fit == FitKind::sphere || cal.fit == FitKind::ellipsoid) {
      const Eigen::Matrix<Scalar, Eigen::Dynamic, 1> c0 = res.col(0);
      e = standardized_residuals<Scalar, 1>(c0);
    } else {
      e = standardized_residuals<Scalar, 3>(res);
    }
    // Phase 1: plain Huber (convex, unique optimum) until it settles; phase 2 adds
    // the hard cut-off, which is not convex and needs a good start.
    huber_weights(e, opt.huber.k, wn, phase2 ? opt.huber.reject : Scalar(0));
    Scalar change = 0;
    for (std::size_t i = 0; i < wn.size(); ++i) change = std::max(change, std::abs(wn[i] - run.w[i]));
    // Outliers inflate the streaming second-difference noise estimate; use a MAD one.
    if (estimate_noise) o2.mag_noise_uT = robust_mag_noise_uT(samples, cal);
    FitResult<Scalar> r2 = weighted_solve(samples, norm, o2, wn);
    run.iterations = it + 1;
    if (unusable_fit(r2.status)) break;
    run.fit = std::move(r2);
    run.w = wn;
    if (change < opt.huber.tolerance) {
      if (phase2) { run.converged = true; break; }
      phase2 = true;
    }
  }
  run.scale2_uT2 = residual_scale2_uT2(samples, run.fit.calibration, run.fit.local_field_offset_ned_uT);
  return run;
}

/// Robust fit of the fixed model k: the best (smallest residual_scale2_uT2) of
/// (a) two-phase IRLS from the unweighted fit of k, (b) for every model nested in
/// k (affine ⊃ diagonal ⊃ bias, ellipsoid ⊃ sphere) its own two-phase IRLS, then
/// the hard cut-off phase of k from its weights, (c) if `prior` is given, the
/// hard cut-off phase of k from those weights. Why (b): plain Huber is not robust
/// to outliers at high leverage (a burst during the only turn of a walk); a richer
/// model bends towards them far enough that the cut-off keeps them, while a model
/// with fewer degrees of freedom leaves them beyond the cut-off. All candidates fit
/// the same model to the same samples, so the one that fits the bulk most tightly
/// is kept (the criterion of an S-estimator). `iterations` adds up all runs.
template <class Scalar>
RobustRun<Scalar> robust_model_fit(const std::vector<Sample<Scalar>>& samples, const CalibrationAccumulator<Scalar>& norm,
                                   const FitOptions<Scalar>& opt, FitKind k, const std::vector<Scalar>* prior) {
  const std::vector<Scalar> ones(samples.size(), Scalar(1));
  FitOptions<Scalar> ok = opt;
  ok.kind = k;
  int total = 0;
  RobustRun<Scalar> best;
  bool have = false;
  auto consider = [&](RobustRun<Scalar>&& run) {
    total += run.iterations;
    if (unusable_fit(run.fit.status)) return;
    if (!have || run.scale2_uT2 < best.scale2_uT2) {
      best = std::move(run);
      have = true;
    }
  };
  // A phase-2-only run of k from the weights w (solved first with them).
  auto from_weights = [&](const std::vector<Scalar>& w, const Calibration<Scalar>& noise_cal) {
    FitOptions<Scalar> o = ok;
    if (opt.errors_in_variables && opt.mag_noise_uT < 0) o.mag_noise_uT = robust_mag_noise_uT(samples, noise_cal);
    const FitResult<Scalar> s = weighted_solve(samples, norm, o, w);
    ++total;
    if (!unusable_fit(s.status)) consider(robust_irls(samples, norm, opt, ok, s, w, true));
  };
  {
    const FitResult<Scalar> s = weighted_solve(samples, norm, ok, ones);
    ++total;
    if (!unusable_fit(s.status)) consider(robust_irls(samples, norm, opt, ok, s, ones, false));
  }
  FitKind nested[2];
  int nn = 0;
  if (k == FitKind::affine) { nested[0] = FitKind::diagonal; nested[1] = FitKind::bias; nn = 2; }
  else if (k == FitKind::diagonal) { nested[0] = FitKind::bias; nn = 1; }
  else if (k == FitKind::ellipsoid) { nested[0] = FitKind::sphere; nn = 1; }
  for (int j = 0; j < nn; ++j) {
    FitOptions<Scalar> om = opt;
    om.kind = nested[j];
    const FitResult<Scalar> s = weighted_solve(samples, norm, om, ones);
    ++total;
    if (unusable_fit(s.status)) continue;
    const RobustRun<Scalar> m = robust_irls(samples, norm, opt, om, s, ones, false);
    total += m.iterations;
    if (!unusable_fit(m.fit.status)) from_weights(m.w, m.fit.calibration);
  }
  if (prior) from_weights(*prior, have ? best.fit.calibration : Calibration<Scalar>::identity());
  best.iterations = total;
  return best;
}

}  // namespace detail

/// Batch calibration fit of a whole log. Without opt.robust it is exactly the
/// streaming CalibrationAccumulator fed in order. With opt.robust:
///  1. the unweighted fit (as without robust) gives the first model kind k
///     (opt.kind, or the automatic choice on the unweighted data);
///  2. a robust fit of k, detail::robust_model_fit: Huber IRLS (per-sample residual
///     vector standardised per axis by 1.4826·MAD, e_i = sqrt(mean_k (r_ik/σ_k)²),
///     weight min(1, k/e_i), until the weights settle), then weight 0 beyond
///     huber.reject σ until settled again; started from the unweighted fit of k and
///     from the rejections of the nested simpler models, keeping the start whose
///     result has the smallest robust residual scale. The raw-noise σ of the
///     errors-in-variables correction is re-estimated robustly (MAD);
///  3. automatic choice only: the choice is made again on the final weights; if it
///     picks another kind, step 2 is repeated for it (also from the current
///     weights), at most twice. candidates and auto_reason describe the choice on
///     the final weights.
/// robust.iterations counts all re-weighted solves; robust.downweighted the samples
/// with final weight < 1.
/// @return FitResult (never throws; status says why a fit is unusable)
template <class Scalar>
FitResult<Scalar> fit_calibration(const std::vector<Sample<Scalar>>& samples, const FitOptions<Scalar>& opt) {
  CalibrationAccumulator<Scalar> acc(models_needed(opt));
  for (const auto& s : samples) acc.add(s);
  FitResult<Scalar> r = acc.solve(opt);
  if (!opt.robust || detail::unusable_fit(r.status)) return r;
  RobustInfo info;
  info.used = true;
  FitKind kind = r.kind;
  detail::RobustRun<Scalar> run = detail::robust_model_fit<Scalar>(samples, acc, opt, kind, nullptr);
  info.iterations = run.iterations;
  if (run.w.empty()) {  // no usable weighted solve: keep the unweighted fit
    r.robust = info;
    return r;
  }
  FitResult<Scalar> out = run.fit;
  if (!opt.kind) {
    FitOptions<Scalar> oa = opt;  // automatic choice on the final weights
    // Kept if the weighted choice cannot be solved: the unweighted choice.
    out.candidates = r.candidates;
    out.auto_reason = r.auto_reason;
    std::string note = " (robust: made on the unweighted data; the choice on the final weights failed)";
    for (int pass = 0; pass < 3; ++pass) {
      if (opt.errors_in_variables && opt.mag_noise_uT < 0)
        oa.mag_noise_uT = detail::robust_mag_noise_uT(samples, run.fit.calibration);
      FitResult<Scalar> chosen = detail::weighted_solve(samples, acc, oa, run.w);
      ++info.iterations;
      if (detail::unusable_fit(chosen.status)) break;
      if (chosen.kind == kind) { out = std::move(chosen); note.clear(); break; }
      // Another kind wins on the re-weighted data: fit it robustly too.
      note = std::string(" (robust: the choice on the final weights did not settle, kept ") + to_string(kind) + ")";
      out.candidates = chosen.candidates;
      out.auto_reason = chosen.auto_reason;
      if (pass == 2) break;
      const FitKind next = chosen.kind;
      detail::RobustRun<Scalar> run2 = detail::robust_model_fit<Scalar>(samples, acc, opt, next, &run.w);
      info.iterations += run2.iterations;
      if (run2.w.empty()) break;
      kind = next;
      run = std::move(run2);
      out = run.fit;
      out.candidates = chosen.candidates;
      out.auto_reason = chosen.auto_reason;
    }
    out.auto_reason += note;
  }
  info.converged = run.converged;
  info.downweighted = 0;
  for (Scalar wi : run.w) info.downweighted += wi < Scalar(1) ? 1 : 0;
  out.robust = info;
  return out;
}

/// This header's explicit instances for the scalar S (EXTERN: extern or empty; precompiled.hpp).
#define MAGCAL_ROBUST_FIT_INSTANCES(EXTERN, S) \
  EXTERN template FitResult<S> fit_calibration(const std::vector<Sample<S>>&, const FitOptions<S>&);
MAGCAL_EXTERN_INSTANCES(MAGCAL_ROBUST_FIT_INSTANCES)

}  // namespace magcal
