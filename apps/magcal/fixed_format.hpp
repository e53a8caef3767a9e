#pragma once
// Fast fixed-point number formatting for the CLI's per-row CSV outputs (the
// heading trace): std::to_chars with std::chars_format::fixed, which the C++17
// standard defines as printf's "%.*f" in the "C" locale, so the text is
// byte-identical to std::snprintf(buf, n, "%.4f", v) — without printf's format
// parsing and multi-precision conversion (about half of `magcal heading`'s CPU).
#include <charconv>
#include <cstdio>
#include <string>
#include <system_error>

namespace magcal::cli {

/// Appends `v` with `precision` digits after the point, exactly as printf("%.*f")
/// in the C locale (including "-0.0000", "inf", "nan"), to `out`.
inline void append_fixed(std::string& out, double v, int precision) {
  char buf[64];
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, precision);
  if (r.ec == std::errc()) {
    out.append(buf, r.ptr);
    return;
  }
  // Too long for the buffer (|v| > ~1e50): the general path.
  const int n = std::snprintf(nullptr, 0, "%.*f", precision, v);
  if (n <= 0) return;
  std::string big(static_cast<std::size_t>(n) + 1, '\0');
  std::snprintf(big.data(), big.size(), "%.*f", precision, v);
  big.resize(static_cast<std::size_t>(n));
  out += big;
}

}  // namespace magcal::cli
