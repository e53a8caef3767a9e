#pragma once
/// @file stream_merge.hpp
/// @brief Merging sensor streams recorded at different rates: where a time falls
/// in another stream (find_bracket), linear interpolation of positions, interval
/// (gap) statistics. Attitudes are interpolated with slerp (frames.hpp); axis
/// maps are in axis_map.hpp, Unix time to decimal years in date.hpp. Used by
/// `magcal import` (apps/magcal/log_import.hpp, docs/import.md).
///
/// No exceptions: functions return a bool.

#include "magcal/frames.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace magcal {

/// Where time t falls in a non-decreasing time series: index i and fraction f with
/// t = times[i] + f·(times[i+1] − times[i]), 0 ≤ f ≤ 1.
struct Bracket {
  std::size_t index{0};  ///< left sample i
  double fraction{0};    ///< f in [0, 1]; 0 when both sides have the same time
  double width_s{0};     ///< times[i+1] − times[i] (s); 0 for a one-sample series
};

/// Finds the bracket of `t_s` in the non-decreasing `times_s` (seconds).
/// A time equal to a sample time brackets with f = 0 (or f = 1 at the last sample).
/// @return false if the series is empty or t_s is outside [times_s.front(), times_s.back()].
inline bool find_bracket(const std::vector<double>& times_s, double t_s, Bracket& out) {
  if (times_s.empty() || !(t_s >= times_s.front()) || !(t_s <= times_s.back())) return false;
  if (times_s.size() == 1) {
    out = Bracket{0, 0.0, 0.0};
    return true;
  }
  auto it = std::upper_bound(times_s.begin(), times_s.end(), t_s);
  std::size_t i = static_cast<std::size_t>(it - times_s.begin());
  i = i == 0 ? 0 : i - 1;
  if (i >= times_s.size() - 1) i = times_s.size() - 2;  // t equals the last time
  const double w = times_s[i + 1] - times_s[i];
  out.index = i;
  out.width_s = w;
  out.fraction = w > 0 ? std::min(1.0, std::max(0.0, (t_s - times_s[i]) / w)) : 0.0;
  return true;
}

/// A geodetic position fix, with the date.
struct PositionFix {
  double time_s{0};        ///< stream time (s)
  double lat_deg{0};       ///< WGS84 latitude (deg)
  double lon_deg{0};       ///< longitude (deg)
  double alt_m{0};         ///< height above the WGS84 ellipsoid (m)
  double decimal_year{0};  ///< date (decimal year); 0 if the stream has none
};

/// Position at time t_s from fixes sorted by time: linear interpolation between
/// the two bracketing fixes (longitude along the shorter way round, result in
/// (−180, 180] when it wrapped), and the first/last fix held outside their range.
/// Linear interpolation of lat/lon is exact to < 1 mm for fixes a few km apart.
/// @return false if `fixes` is empty (out is unchanged).
inline bool interpolate_position(const std::vector<PositionFix>& fixes,
                                 const std::vector<double>& fix_times_s, double t_s, PositionFix& out) {
  if (fixes.empty() || fixes.size() != fix_times_s.size()) return false;
  if (t_s <= fix_times_s.front()) {
    out = fixes.front();
  } else if (t_s >= fix_times_s.back()) {
    out = fixes.back();
  } else {
    Bracket b;
    find_bracket(fix_times_s, t_s, b);
    const PositionFix& p = fixes[b.index];
    const PositionFix& q = fixes[b.index + 1];
    const double f = b.fraction;
    out.lat_deg = p.lat_deg + f * (q.lat_deg - p.lat_deg);
    const double dlon = wrap_180_deg(q.lon_deg - p.lon_deg);
    out.lon_deg = p.lon_deg + f * dlon;
    if (out.lon_deg > 180.0 || out.lon_deg <= -180.0) out.lon_deg = wrap_180_deg(out.lon_deg);
    out.alt_m = p.alt_m + f * (q.alt_m - p.alt_m);
    out.decimal_year = p.decimal_year + f * (q.decimal_year - p.decimal_year);
  }
  out.time_s = t_s;
  return true;
}

/// Sampling-interval statistics of a time series.
struct IntervalStats {
  std::size_t intervals{0};   ///< number of consecutive differences (samples − 1)
  double median_s{0};         ///< median interval (s)
  double largest_s{0};        ///< largest interval (s)
  double largest_at_s{0};     ///< time of the sample that starts the largest interval (s)
  std::size_t gaps{0};        ///< intervals longer than gap_factor × median
  double gap_threshold_s{0};  ///< gap_factor × median (s)
};

/// Interval statistics of the non-decreasing `times_s`. A gap is an interval
/// longer than `gap_factor` × the median interval (a dropout, or a logger pause).
/// Fewer than two samples give all zeros.
inline IntervalStats interval_stats(const std::vector<double>& times_s, double gap_factor = 5.0) {
  IntervalStats st;
  if (times_s.size() < 2) return st;
  std::vector<double> d(times_s.size() - 1);
  for (std::size_t i = 0; i + 1 < times_s.size(); ++i) {
    d[i] = times_s[i + 1] - times_s[i];
    if (d[i] > st.largest_s || i == 0) {
      st.largest_s = d[i];
      st.largest_at_s = times_s[i];
    }
  }
  st.intervals = d.size();
  std::vector<double> sorted = d;
  const std::size_t mid = sorted.size() / 2;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(mid), sorted.end());
  st.median_s = sorted[mid];
  st.gap_threshold_s = gap_factor * st.median_s;
  for (double x : d)
    if (x > st.gap_threshold_s) ++st.gaps;
  return st;
}

}  // namespace magcal
