#pragma once
// Fast fixed-point number formatting for the CLI's per-row CSV outputs (the
// heading trace): std::to_chars with std::chars_format::fixed, which the C++17
// standard defines as printf's "%.*f" in the "C" locale, so the text is
// byte-identical to std::snprintf(buf, n, "%.4f", v) — without printf's format
// parsing and multi-precision conversion (about half of `magcal heading`'s CPU).
// Values of moderate size (all of the trace's) take an exact integer path that
// is faster still than to_chars (whose fixed mode was 45 % of `magcal heading`).
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <system_error>

namespace magcal::cli {

__extension__ typedef unsigned __int128 fixed_format_u128;  ///< GCC/Clang 128-bit integer (exact products)

/// Appends `v` with 0–9 digits after the point when |v|·10^precision < 2^64,
/// exactly as printf("%.*f") (see append_fixed); returns false, appending
/// nothing, for anything else. Exact integer arithmetic on the double's bits:
/// v = m·2^e, so v·10^p = m·10^p·2^e is rounded to an integer with ties to even
/// (printf's rounding of the exact binary value), then printed as digits.
inline bool append_fixed_small(std::string& out, double v, int precision) {
  static constexpr std::uint64_t pow10[] = {1u,      10u,      100u,      1000u,      10000u,
                                            100000u, 1000000u, 10000000u, 100000000u, 1000000000u};
  if (precision < 0 || precision > 9 || !(std::fabs(v) < 1e15)) return false;  // also NaN
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  const bool negative = (bits >> 63) != 0;
  const int biased_exponent = static_cast<int>((bits >> 52) & 0x7FF);
  std::uint64_t m = bits & ((std::uint64_t(1) << 52) - 1);
  int e = -1074;  // subnormal
  if (biased_exponent != 0) {
    m |= std::uint64_t(1) << 52;
    e = biased_exponent - 1075;
  }
  // |v| < 1e15 < 2^50 with m ≥ 2^52 (or a subnormal): e < 0, so v·10^p = x / 2^s.
  const fixed_format_u128 x = static_cast<fixed_format_u128>(m) * pow10[precision];  // < 2^83
  const int s = -e;
  if (s <= 0) return false;
  fixed_format_u128 q = 0;
  if (s < 128) {
    q = x >> s;
    const fixed_format_u128 rem = x - (q << s), half = static_cast<fixed_format_u128>(1) << (s - 1);
    if (rem > half || (rem == half && (q & 1) != 0)) ++q;
  }  // else x < 2^83 < half: rounds to 0
  if ((q >> 64) != 0) return false;
  std::uint64_t n = static_cast<std::uint64_t>(q);
  char buf[32];
  char* p = buf + sizeof buf;
  for (int i = 0; i < precision; ++i) {
    *--p = static_cast<char>('0' + n % 10);
    n /= 10;
  }
  if (precision > 0) *--p = '.';
  do {
    *--p = static_cast<char>('0' + n % 10);
    n /= 10;
  } while (n != 0);
  if (negative) *--p = '-';  // printf prints "-0.0000" for −0 and small negatives too
  out.append(p, buf + sizeof buf);
  return true;
}

/// Appends `v` with `precision` digits after the point, exactly as printf("%.*f")
/// in the C locale (including "-0.0000", "inf", "nan"), to `out`.
inline void append_fixed(std::string& out, double v, int precision) {
  if (append_fixed_small(out, v, precision)) return;  // angles, times: exact integer path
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
