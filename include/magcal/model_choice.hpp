#pragma once
/// @file model_choice.hpp
/// @brief The automatic model choice of CalibrationAccumulator::solve (FitOptions::kind
/// empty) among the reference-aided fits affine, diagonal and bias.
///
/// Without the prior, for each candidate m the expected squared heading error over
/// the evaluation attitudes (coverage.hpp) is estimated as
///     score_m = mean_j var_m,j + max(0, mean_j Δ_m,j² − mean_j (var_ref,j − var_m,j))
/// where var is the covariance-propagated heading variance, Δ the heading
/// difference to the richest well-determined fit (ref, normally affine) and
/// var_ref − var_m the variance of that difference when m is correct (for nested
/// least-squares models the restricted fit is efficient, so Cov(ψ_m, ψ_ref) ≈ Var ψ_m,
/// Hausman). The estimated model-error bias² is thus Δ² minus its noise, clipped
/// at 0, and counted only when significant (Δ² > 3·(var_ref − var_m), about the 95 %
/// point of a Hausman-type test with ~2 effective degrees of freedom): a poorly
/// determined richer fit can hide a bias but must not invent one. Each candidate is
/// compared with every richer well-fitted model and the largest bias estimate is
/// kept. The smallest score wins; auto_reason lists the scores.
///
/// With the prior (MAP fits) the richest well-fitted model is chosen: its posterior
/// already holds the simpler models; the scores are still reported for comparison.

#include "magcal/coverage.hpp"
#include "magcal/fit_result.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace magcal {
namespace detail {

/// The automatic choice among the solved candidates fits[i] of the models order[i]
/// (richest first), with the heading evaluated in the model field F (NED, µT) at
/// the attitudes `ev`. Fills r.kind, r.candidates and r.auto_reason and returns
/// the index of the chosen fit (the simplest, order[2], when none could be fitted).
template <class Scalar>
int choose_model(const ModelFit<Scalar> (&fits)[3], const FitKind (&order)[3], const Vector3<Scalar>& F,
                 const EvaluationAttitudes<Scalar>& ev, bool map, FitResult<Scalar>& r) {
  constexpr Scalar kBiasSignificance = Scalar(3);
  const Scalar r2d2 = rad_to_deg(Scalar(1)) * rad_to_deg(Scalar(1));
  int ref = -1;
  for (int i = 0; i < 3 && ref < 0; ++i)
    if (fits[i].status == Status::ok) ref = i;
  if (ref < 0) {
    r.kind = order[2];
    r.auto_reason = "no reference-aided model could be fitted: " + fits[0].reason + "; " + fits[1].reason + "; " + fits[2].reason;
    return 2;
  }
  const int ne = ev.count();
  std::vector<Scalar> var[3];
  Scalar mean_var[3] = {0, 0, 0};
  for (int i = 0; i < 3; ++i)
    if (fits[i].status == Status::ok) {
      var[i].resize(static_cast<std::size_t>(ne));
      mean_var[i] = predicted_heading_variance(fits[i].cal, fits[i].cov, Vector3<Scalar>(F + fits[i].dF), ev, var[i].data());
    }
  int best = -1;
  for (int i = 0; i < 3; ++i) {
    FitCandidate<Scalar> c;
    c.kind = order[i];
    c.status = fits[i].status;
    if (fits[i].status == Status::ok) {
      // Model-error bias² against every richer well-fitted model; the largest
      // estimate wins (a noisy richer model only hides bias, it cannot create it).
      Scalar bias2 = 0;
      for (int rr = 0; rr < i; ++rr) {
        if (fits[rr].status != Status::ok) continue;
        Scalar d2 = 0, dv = 0;
        for (int j = 0; j < ne; ++j) {
          const Scalar d = heading_difference(fits[i].cal, fits[rr].cal, ev.attitude(j), F);
          d2 += d * d;
          dv += var[rr][static_cast<std::size_t>(j)] - var[i][static_cast<std::size_t>(j)];
        }
        d2 /= Scalar(ne);
        dv = std::max(Scalar(0), dv / Scalar(ne));
        // Count the bias only when the difference is significant: under "m is
        // correct" d2 ≈ dv·χ²_ν/ν with few effective degrees of freedom (the 40
        // attitudes are strongly correlated); 3·dv is about the 95 % point for ν = 2.
        if (d2 > kBiasSignificance * dv) bias2 = std::max(bias2, d2 - dv);
      }
      c.variance_deg2 = mean_var[i] * r2d2;
      c.model_bias2_deg2 = bias2 * r2d2;
      c.score_deg2 = c.variance_deg2 + c.model_bias2_deg2;
      if (best < 0 || c.score_deg2 < r.candidates[static_cast<std::size_t>(best)].score_deg2) best = i;
    }
    r.candidates.push_back(c);
  }
  // With the prior the richest well-fitted model is the answer: its posterior
  // already holds the simpler models (cross terms 0 ± cross_sigma), and a
  // simpler model's smaller σ only comes from assuming its held terms exact.
  if (map) best = ref;
  r.kind = order[best];
  r.auto_reason = map ? std::string("chose ") + to_string(r.kind) +
                            ": with the prior the richest model that could be fitted (its posterior includes the "
                            "simpler ones); for comparison, expected squared heading errors at " +
                            std::to_string(ne) + " evaluation attitudes"
                      : std::string("chose ") + to_string(r.kind) + ": lowest expected squared heading error at " +
                            std::to_string(ne) + " evaluation attitudes (predicted variance + model-error bias² "
                            "estimated against the richer fits)";
  for (const auto& c : r.candidates) {
    r.auto_reason += std::string("; ") + to_string(c.kind) + " ";
    if (c.status == Status::ok)
      r.auto_reason += detail::fmt(std::sqrt(double(c.score_deg2)), "%.3f") + "° (σ " +
                       detail::fmt(std::sqrt(double(c.variance_deg2)), "%.3f") + "°, bias " +
                       detail::fmt(std::sqrt(double(c.model_bias2_deg2)), "%.3f") + "°)";
    else
      r.auto_reason += std::string(to_string(c.status));
  }
  return best;
}

}  // namespace detail
}  // namespace magcal
