#pragma once
// Small text helpers the CLI's messages, tables and files share.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>
#include <system_error>

namespace magcal::cli {

/// One number through a printf format ("%.2f", "%.0f°", "%.15g"): at most 63 characters.
inline std::string fmt(const char* printf_format, double v) {
  char b[64];
  std::snprintf(b, sizeof b, printf_format, v);
  return b;
}

/// The shortest text that reads back as the same double (std::to_chars), for messages
/// that quote a value from the input.
inline std::string shortest(double v) {
  char b[32];
  const auto r = std::to_chars(b, b + sizeof b, v);
  return std::string(b, r.ptr);
}

/// Parses all of `s` as a finite decimal number (std::from_chars: no locale; one
/// leading '+' allowed). False, `out` unspecified, for anything else.
inline bool parse_finite(const std::string& s, double& out) {
  const char* b = s.data();
  const char* e = b + s.size();
  if (b != e && *b == '+') ++b;
  if (b == e) return false;
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e && std::isfinite(out);
}

/// `s` without leading and trailing spaces and tabs.
inline std::string trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t')) --e;
  return s.substr(b, e - b);
}

}  // namespace magcal::cli
