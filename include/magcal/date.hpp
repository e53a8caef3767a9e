#pragma once
/// @file date.hpp
/// @brief Calendar dates and Unix times to decimal years, the time argument of the
/// magnetic models.
///
/// A decimal year is year + (day of year − 1 + fraction of day) / days in year,
/// the convention of NOAA's WMM software and GeographicLib's MagneticField tool
/// (2025-01-01T00:00 is 2025.0; 2025-07-02T12:00 is 2025.5). No exceptions, no
/// locale: parse_date() returns false on malformed text.

#include <cmath>
#include <cstddef>

namespace magcal {

/// True for Gregorian leap years.
constexpr bool is_leap_year(int year) {
  return (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
}

/// Days in a Gregorian month (1..12) of a year.
constexpr int days_in_month(int year, int month) {
  constexpr int days[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return month == 2 && is_leap_year(year) ? 29 : days[month - 1];
}

/// Decimal year of a UTC date and time of day.
/// Preconditions: month 1..12, day 1..days_in_month, 0 ≤ seconds_of_day < 86400.
constexpr double decimal_year(int year, int month, int day, double seconds_of_day = 0.0) {
  int doy = day - 1;
  for (int m = 1; m < month; ++m) doy += days_in_month(year, m);
  const double days_in_year = is_leap_year(year) ? 366.0 : 365.0;
  return year + (doy + seconds_of_day / 86400.0) / days_in_year;
}

namespace detail {
inline bool parse_uint(const char*& p, const char* end, int digits, int& out) {
  out = 0;
  for (int i = 0; i < digits; ++i, ++p) {
    if (p == end || *p < '0' || *p > '9') return false;
    out = out * 10 + (*p - '0');
  }
  return true;
}
}  // namespace detail

/// Parses an ISO 8601 date `YYYY-MM-DD`, optionally followed by `THH:MM[:SS[.fff]]`
/// (or a space instead of `T`) and an optional `Z`, into a decimal year (UTC).
/// @return false if the text is not such a date or names an impossible day.
inline bool parse_iso_date(const char* text, std::size_t length, double& decimal_year_out) {
  const char* p = text;
  const char* end = text + length;
  int y = 0, mo = 0, d = 0;
  if (!detail::parse_uint(p, end, 4, y) || p == end || *p++ != '-' ||
      !detail::parse_uint(p, end, 2, mo) || p == end || *p++ != '-' ||
      !detail::parse_uint(p, end, 2, d))
    return false;
  if (mo < 1 || mo > 12 || d < 1 || d > days_in_month(y, mo)) return false;
  double sec = 0.0;
  if (p != end && (*p == 'T' || *p == ' ')) {
    ++p;
    int hh = 0, mm = 0, ss = 0;
    if (!detail::parse_uint(p, end, 2, hh) || p == end || *p++ != ':' ||
        !detail::parse_uint(p, end, 2, mm))
      return false;
    double frac = 0.0;
    if (p != end && *p == ':') {
      ++p;
      if (!detail::parse_uint(p, end, 2, ss)) return false;
      if (p != end && *p == '.') {
        ++p;
        double scale = 0.1;
        if (p == end || *p < '0' || *p > '9') return false;
        while (p != end && *p >= '0' && *p <= '9') { frac += (*p++ - '0') * scale; scale *= 0.1; }
      }
    }
    if (hh > 23 || mm > 59 || ss > 60) return false;
    sec = hh * 3600.0 + mm * 60.0 + ss + frac;
    if (sec >= 86400.0) sec = 86400.0 - 1e-6;  // a leap second stays in its day
  }
  if (p != end && *p == 'Z') ++p;
  if (p != end) return false;
  decimal_year_out = decimal_year(y, mo, d, sec);
  return true;
}

/// A UTC calendar date and time of day.
struct CivilTime {
  ///@{
  /// Gregorian calendar date (UTC): year, month 1–12, day of the month 1–31.
  int year{1970}, month{1}, day{1};
  ///@}
  double seconds_of_day{0};  ///< seconds since 00:00 UTC of that day, in [0, 86400)
};

/// UTC date of a Unix time (seconds since 1970-01-01T00:00Z, leap seconds not
/// counted, as POSIX time and GNSS receivers' UTC output). Uses H. Hinnant's
/// days-to-civil algorithm (exact for any proleptic Gregorian date).
inline CivilTime civil_from_unix_seconds(double unix_s) {
  const double days_f = std::floor(unix_s / 86400.0);
  long long z = static_cast<long long>(days_f) + 719468;
  const long long era = (z >= 0 ? z : z - 146096) / 146097;
  const long long doe = z - era * 146097;
  const long long yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const long long doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const long long mp = (5 * doy + 2) / 153;
  CivilTime c;
  c.day = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  c.month = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  c.year = static_cast<int>(yoe + era * 400 + (c.month <= 2 ? 1 : 0));
  c.seconds_of_day = unix_s - days_f * 86400.0;
  return c;
}

/// Decimal year (date.hpp convention) of a Unix time in seconds (UTC).
inline double decimal_year_from_unix_seconds(double unix_s) {
  const CivilTime c = civil_from_unix_seconds(unix_s);
  return decimal_year(c.year, c.month, c.day, c.seconds_of_day);
}

}  // namespace magcal
