#pragma once
/// @file unit_check.hpp
/// @brief Is the magnetometer in the unit the caller assumed (µT)? A streaming
/// check that hard iron cannot trip: it judges the field's magnitude about the
/// readings' centre, never |raw| itself.
///
/// Design notes (the evidence, the bands and their derivation, measurements): docs/design/unit_check.md.

#include "magcal/lsq_solver.hpp"
#include "magcal/sample.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace magcal {

/// Where a UnitCheckResult's ratio comes from.
enum class UnitEvidence {
  none,          ///< too little data or rotation: nothing measured
  field_change,  ///< median |Δraw| / |Δ(reference field)| over well-separated pairs
  sphere,        ///< sphere radius about the readings' centre / |F|
};

/// The verdict of a unit check.
enum class UnitVerdict {
  undetermined,  ///< not enough rotation to judge: say nothing
  consistent,    ///< the ratio is within the band of a correct unit
  inconsistent,  ///< the ratio is outside it (match names a unit factor that explains it, if any)
};

/// "undetermined", "consistent", "inconsistent".
inline const char* to_string(UnitVerdict v) {
  switch (v) {
    case UnitVerdict::undetermined: return "undetermined";
    case UnitVerdict::consistent: return "consistent";
    case UnitVerdict::inconsistent: return "inconsistent";
  }
  return "undetermined";
}

/// Thresholds of UnitCheck (docs/design/unit_check.md derives them).
template <class Scalar> struct UnitCheckConfig {
  Scalar pair_min_change{Scalar(0.3)};     ///< a pair needs |Δh| ≥ this × |F| (≈ 17° of rotation)
  long min_pairs{10};              ///< fewest pairs for the field-change evidence
  Scalar band_low{Scalar(0.5)};            ///< field-change ratio band of a correct unit: low end
  Scalar band_high{Scalar(2.0)};           ///< … high end
  Scalar sphere_band_low{Scalar(0.25)};    ///< sphere ratio band of a correct unit: low end
  Scalar sphere_band_high{Scalar(10.0)};   ///< … high end
  Scalar sphere_max_rel_sigma{Scalar(0.05)};  ///< largest σ_r / r for the sphere to count
  Scalar sphere_max_rel_residual{Scalar(0.25)};  ///< largest radial residual RMS / r for the sphere to count
  long sphere_min_samples{50};     ///< fewest samples for the sphere to count
};

/// Result of UnitCheck::evaluate().
template <class Scalar> struct UnitCheckResult {
  UnitVerdict verdict{UnitVerdict::undetermined};  ///< consistent, a unit mistake, or undetermined
  UnitEvidence evidence{UnitEvidence::none};       ///< what the verdict rests on (field change, sphere)
  /// Measured magnitude ratio (readings / model, 1 for a correct unit); 0 if none.
  Scalar ratio{Scalar(0)};
  /// Index into the candidate factors of the one whose band contains the ratio,
  /// −1 if none (or if consistent/undetermined).
  int match{-1};
  long pairs{0};                 ///< field-change pairs found
  long samples{0};               ///< samples added
  Scalar model_field_uT{0};      ///< mean model |F| (µT)
  Scalar sphere_radius_uT{0};    ///< fitted radius (unit of the readings; 0 if the fit failed)
  Scalar sphere_rel_sigma{Scalar(0)};    ///< σ_r / r of the fit (∞ if it failed)
  Scalar sphere_rel_residual{Scalar(0)};  ///< radial residual RMS / r of the fit (∞ if it failed)
};

/// Streaming unit check: add() every sample (O(1) memory, no allocation), then
/// evaluate(). Samples with non-finite values are ignored.
template <class Scalar> class UnitCheck {
 public:
  /// An empty check with the decision bands of `cfg`.
  explicit UnitCheck(const UnitCheckConfig<Scalar>& cfg = UnitCheckConfig<Scalar>()) : cfg_(cfg) {}

  /// Adds one sample: mag_raw_uT in the unit assumed (µT), field_ned_uT the model field
  /// (µT), q_nb the reference attitude; the field-change evidence uses only
  /// samples with has_reference_heading.
  void add(const Sample<Scalar>& s) {
    if (!detail::all_finite(s.mag_raw_uT) || !detail::all_finite(s.field_ned_uT) ||
        !detail::all_finite(s.q_nb.coeffs()))
      return;
    const Scalar F = s.field_ned_uT.norm();
    if (!(F > 0)) return;
    if (n_ == 0) {
      o_ = s.mag_raw_uT;
      s0_ = F;
    }
    ++n_;
    fsum_ += F;
    const Vector3<Scalar> u = (s.mag_raw_uT - o_) / s0_;
    sphere_.add_row(Eigen::Matrix<Scalar, 4, 1>(2 * u.x(), 2 * u.y(), 2 * u.z(), Scalar(1)),
                    Eigen::Matrix<Scalar, 1, 1>(u.squaredNorm()));
    if (!s.has_reference_heading || !(s.q_nb.squaredNorm() > Scalar(1e-12))) return;
    const Vector3<Scalar> h = s.field_body_uT();
    if (!have_anchor_) {
      anchor_raw_ = s.mag_raw_uT;
      anchor_h_ = h;
      have_anchor_ = true;
      return;
    }
    const Scalar dh = (h - anchor_h_).norm();
    if (!(dh >= cfg_.pair_min_change * F)) return;
    const Scalar dr = (s.mag_raw_uT - anchor_raw_).norm();
    anchor_raw_ = s.mag_raw_uT;
    anchor_h_ = h;
    ++pairs_;
    const Scalar ratio = dr / dh;
    int b = 0;
    if (ratio > 0) {
      const Scalar x = std::log(ratio / hist_min()) / std::log(hist_step());
      b = x < 0 ? 0 : x >= Scalar(hist_bins - 1) ? hist_bins - 1 : static_cast<int>(x);
    }
    ++hist_[static_cast<std::size_t>(b)];
  }

  /// Evaluates the evidence (docs/design/unit_check.md). `factors`: the candidate unit
  /// mistakes as ratio factors, e.g. {10, 1000, 0.01} for data in mG, nT, G read
  /// as µT; result.match is the index of the factor f whose band f·[low, high]
  /// contains the ratio.
  UnitCheckResult<Scalar> evaluate(const std::vector<Scalar>& factors = std::vector<Scalar>()) const {
    UnitCheckResult<Scalar> r;
    r.samples = n_;
    r.pairs = pairs_;
    r.model_field_uT = n_ > 0 ? fsum_ / Scalar(n_) : Scalar(0);
    r.sphere_rel_sigma = r.sphere_rel_residual = std::numeric_limits<Scalar>::infinity();
    if (n_ >= 5) {
      const auto s = sphere_.solve();
      if (s.ok()) {
        const Vector3<Scalar> c = s.x.col(0).template head<3>();
        const Scalar r2 = s.x(3, 0) + c.squaredNorm();
        if (r2 > 0) {
          const Scalar rad = std::sqrt(r2);
          Eigen::Matrix<Scalar, 4, 1> g(2 * c.x(), 2 * c.y(), 2 * c.z(), Scalar(1));
          const Scalar var_r2 = g.dot(s.covariance(0) * g);
          r.sphere_radius_uT = rad * s0_;
          r.sphere_rel_sigma = std::sqrt(std::max(var_r2, Scalar(0))) / (2 * r2);
          // Algebraic residual e ≈ 2·r·δ (δ the radial residual), as in calibration_accumulator.hpp.
          r.sphere_rel_residual = s.residual_rms(0) / (2 * r2);
        }
      }
    }
    const auto in = [](Scalar v, Scalar lo, Scalar hi) { return v >= lo && v <= hi; };
    const auto judge = [&](Scalar ratio, Scalar lo, Scalar hi) {
      r.ratio = ratio;
      if (in(ratio, lo, hi)) {
        r.verdict = UnitVerdict::consistent;
        return;
      }
      r.verdict = UnitVerdict::inconsistent;
      for (std::size_t k = 0; k < factors.size(); ++k)
        if (factors[k] > 0 && in(ratio / factors[k], lo, hi)) r.match = static_cast<int>(k);
    };
    if (pairs_ >= cfg_.min_pairs) {
      r.evidence = UnitEvidence::field_change;
      judge(median_ratio(), cfg_.band_low, cfg_.band_high);
    } else if (n_ >= cfg_.sphere_min_samples && r.sphere_rel_sigma <= cfg_.sphere_max_rel_sigma &&
               r.sphere_rel_residual <= cfg_.sphere_max_rel_residual && r.model_field_uT > 0) {
      r.evidence = UnitEvidence::sphere;
      judge(r.sphere_radius_uT / r.model_field_uT, cfg_.sphere_band_low, cfg_.sphere_band_high);
    }
    return r;
  }

  long samples() const { return n_; }  ///< samples accepted
  long pairs() const { return pairs_; }  ///< field-change pairs so far

 private:
  static constexpr int hist_bins = 1164;  // ratios 1e-5 … 1e5 in steps of 2 %
  static constexpr Scalar hist_min() { return Scalar(1e-5); }
  static constexpr Scalar hist_step() { return Scalar(1.02); }

  Scalar median_ratio() const {
    const long need = (pairs_ + 1) / 2;
    long cum = 0;
    for (int b = 0; b < hist_bins; ++b) {
      cum += static_cast<long>(hist_[static_cast<std::size_t>(b)]);
      if (cum >= need) return hist_min() * std::pow(hist_step(), Scalar(b) + Scalar(0.5));
    }
    return Scalar(0);
  }

  UnitCheckConfig<Scalar> cfg_;
  IncrementalQR<Scalar, 4, 1> sphere_;
  Vector3<Scalar> o_{Vector3<Scalar>::Zero()};
  Scalar s0_{1};
  Scalar fsum_{Scalar(0)};
  long n_{0}, pairs_{0};
  bool have_anchor_{false};
  Vector3<Scalar> anchor_raw_{Vector3<Scalar>::Zero()}, anchor_h_{Vector3<Scalar>::Zero()};
  std::array<std::uint32_t, hist_bins> hist_{};
};

}  // namespace magcal
