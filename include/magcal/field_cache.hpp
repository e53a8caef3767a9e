#pragma once
/// @file field_cache.hpp
/// @brief A reference field that is re-evaluated only when it could have changed.
///
/// A walk or a drive samples the field at 10–100 Hz, but the model field changes
/// by a few nT per km. CachedReferenceField keeps the last evaluation and returns
/// it until the position or time has moved far enough that the field *could*
/// have changed by more than a tolerance. With b the field vector in a fixed
/// (earth-centred) frame and R the local NED frame, B_ned = Rᵀb, so
///
///   |ΔB_ned| ≤ |Δb| + ‖ΔR‖·F₀ ≤ G_h·d_h + G_v·|Δh| + G_t·|Δt| + F₀·(|Δφ| + |Δλ|)
///
/// (triangle inequality along the path "horizontally, then vertically, then in
/// time"): d_h is the horizontal distance in km on a sphere of radius 6400 km
/// (not smaller than WGS84's radii of curvature, 6335–6400 km, so the distance is
/// not underestimated), Δh in km, Δt in years, F₀ the cached total field, and
/// |Δφ| + |Δλ| (rad, Δλ wrapped to ±π) bounds the angle the NED frame turns (its
/// rotation rate is |dφ| along a meridian and |dλ| along a parallel). The frame
/// term matters: near a pole a short move east turns north by a large angle.
/// G_h is the gradient of the earth-fixed vector b, G_v and G_t of B (the same
/// for both frames).
///
/// Default bounds (FieldChangeBounds) are ≥ 1.5× the maxima measured for WMM2025
/// (2025–2030, 0.5° grid) and IGRF-14 (every epoch 1900–2030, 1° grid), latitudes
/// to ±89.9°, heights −1 km and 0: G_h 25.3 nT/km, G_v 35.6 nT/km, G_t 303 nT/yr
/// (IGRF 1940–1945; WMM2025 alone: 24.8, 34.9, 224). tests/test_field_cache.cpp
/// re-measures them on a coarser grid. Fields weaken with height, so the bounds
/// hold above the surface too. They do NOT hold for crustal models of high degree
/// (EMM): pass your own bounds.
///
/// Angles (declination, inclination) are computed from the cached vector, so
/// their error is at most tolerance/H rad; near the magnetic poles H is small.
/// Rates are cached with the value. time_in_range / height_in_range are
/// recomputed for every call, so a cached value never hides a validity change.

#include "magcal/reference_field.hpp"

#include <cmath>
#include <cstddef>

namespace magcal {

/// Conservative bounds on how fast the model's NED field vector can change.
struct FieldChangeBounds {
  double horizontal_nT_per_km{40.0};  ///< |∂b/∂s| of the earth-fixed vector per km of horizontal travel
  double vertical_nT_per_km{55.0};    ///< |∂B/∂h| per km of height change
  double secular_nT_per_year{460.0};  ///< |∂B/∂t| per year
};

/// Wraps a ReferenceField and re-evaluates it only when needed (see file comment).
/// Not thread-safe (it holds the last value); use one per thread.
class CachedReferenceField {
 public:
  /// @param field the model (shared, cheap to copy)
  /// @param tolerance_nT the largest allowed |cached − fresh| of ned_nT, nT (> 0)
  /// @param bounds gradient bounds valid for @p field
  explicit CachedReferenceField(ReferenceField field, double tolerance_nT = 10.0, FieldChangeBounds bounds = {})
      : field_(std::move(field)), tolerance_nT_(tolerance_nT), bounds_(bounds) {}

  /// The field at a point, from the cache when it cannot have moved by more than
  /// tolerance_nT() since the last evaluation. Arguments as ReferenceField::evaluate.
  /// No heap allocation on a cache hit.
  /// @throws ReferenceFieldError for a latitude outside [−90, 90] or non-finite input.
  const FieldValue& evaluate(double decimal_year, double lat_deg, double lon_deg, double height_m) {
    ++calls_;
    if (!(lat_deg >= -90.0 && lat_deg <= 90.0) || !std::isfinite(lon_deg) || !std::isfinite(height_m) ||
        !std::isfinite(decimal_year))
      return refresh(decimal_year, lat_deg, lon_deg, height_m);  // throws with the model's message
    // At the cached point itself (a stationary log) the bound is 0: skip computing it.
    const bool same_point = valid_ && lat_deg == lat_deg_ && lon_deg == lon_deg_ && height_m == height_m_ &&
                            decimal_year == decimal_year_ && tolerance_nT_ >= 0.0;
    if (same_point || (valid_ && possible_change_nT(decimal_year, lat_deg, lon_deg, height_m) <= tolerance_nT_)) {
      value_.time_in_range = field_.time_in_range(decimal_year);
      value_.height_in_range = field_.height_in_range(height_m);
      return value_;
    }
    return refresh(decimal_year, lat_deg, lon_deg, height_m);
  }

  /// Upper bound (nT) on |B(now) − B(cached point)| for a move to the given point;
  /// +inf if nothing is cached.
  double possible_change_nT(double decimal_year, double lat_deg, double lon_deg, double height_m) const {
    if (!valid_) return HUGE_VAL;
    constexpr double deg = 3.14159265358979323846 / 180.0;
    constexpr double radius_km = 6400.0;
    const double dlat = (lat_deg - lat_deg_) * deg;
    const double dlon = (lon_deg - lon_deg_) * deg;
    const double s1 = std::sin(0.5 * dlat), s2 = std::sin(0.5 * dlon);
    const double a = s1 * s1 + std::cos(lat_deg * deg) * std::cos(lat_deg_ * deg) * s2 * s2;
    const double d_h_km = 2.0 * radius_km * std::asin(std::sqrt(std::fmin(1.0, a)));
    const double d_v_km = std::fabs(height_m - height_m_) * 1e-3;
    const double d_t = std::fabs(decimal_year - decimal_year_);
    const double frame_turn_rad = std::fabs(dlat) + std::fabs(std::remainder(dlon, 2.0 * 3.14159265358979323846));
    return bounds_.horizontal_nT_per_km * d_h_km + bounds_.vertical_nT_per_km * d_v_km +
           bounds_.secular_nT_per_year * d_t + value_.total_nT * frame_turn_rad;
  }

  /// Number of model evaluations so far (cache misses).
  std::size_t evaluations() const { return evaluations_; }
  /// Number of evaluate() calls so far (hits + misses).
  std::size_t calls() const { return calls_; }
  /// Forgets the cached value; the next evaluate() evaluates the model.
  void invalidate() { valid_ = false; }
  /// The wrapped model.
  const ReferenceField& field() const { return field_; }
  double tolerance_nT() const { return tolerance_nT_; }  ///< largest allowed |cached − fresh| of ned_nT (nT)
  const FieldChangeBounds& bounds() const { return bounds_; }  ///< the gradient bounds in use

 private:
  const FieldValue& refresh(double decimal_year, double lat_deg, double lon_deg, double height_m) {
    value_ = field_.evaluate(decimal_year, lat_deg, lon_deg, height_m);
    ++evaluations_;
    valid_ = true;
    decimal_year_ = decimal_year;
    lat_deg_ = lat_deg;
    lon_deg_ = lon_deg;
    height_m_ = height_m;
    return value_;
  }

  ReferenceField field_;
  double tolerance_nT_;
  FieldChangeBounds bounds_;
  FieldValue value_{};
  bool valid_{false};
  double decimal_year_{0}, lat_deg_{0}, lon_deg_{0}, height_m_{0};
  std::size_t evaluations_{0}, calls_{0};
};

}  // namespace magcal
