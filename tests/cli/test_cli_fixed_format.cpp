// append_fixed (fixed_format.hpp, the heading trace's number formatting) gives
// exactly the text of printf("%.*f") in the C locale.
#include "fixed_format.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {

std::string printf_fixed(double v, int precision) {
  std::vector<char> b(static_cast<std::size_t>(std::snprintf(nullptr, 0, "%.*f", precision, v)) + 1);
  std::snprintf(b.data(), b.size(), "%.*f", precision, v);
  return std::string(b.data());
}

std::string ours(double v, int precision) {
  std::string s = "x";
  magcal::cli::append_fixed(s, v, precision);
  return s.substr(1);
}

}  // namespace

TEST_CASE("fixed format: append_fixed equals printf %.4f and %.6f", "[cli][fixed_format]") {
  std::vector<double> v = {0.0,     -0.0,     0.00005,  -0.00005, 0.00015, 1.00005, 359.99995, -179.99995,
                           2.5e-5,  1e-300,   -1e-300,  0.5,      1.5,     2.5,     1e15,      123456789.123456789,
                           1e49,    -1e49,    1e300,    -1e300,   std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::denorm_min(),
                           std::numeric_limits<double>::max()};
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(-720.0, 720.0), tiny(-1e-3, 1e-3), time(0.0, 1e7);
  for (int i = 0; i < 20000; ++i) {
    v.push_back(angle(rng));
    v.push_back(tiny(rng));
    v.push_back(time(rng));
    // Exact ties at the 4th and 6th decimal in binary-representable form.
    v.push_back(std::ldexp(static_cast<double>(i), -7));
  }
  std::size_t bad = 0;
  std::string first_bad;
  for (const double x : v)
    for (const int p : {4, 6})
      if (ours(x, p) != printf_fixed(x, p)) {
        if (bad++ == 0) first_bad = printf_fixed(x, p) + " vs " + ours(x, p);
      }
  INFO(first_bad);
  CHECK(bad == 0);
  CHECK(ours(std::numeric_limits<double>::quiet_NaN(), 4) == printf_fixed(std::numeric_limits<double>::quiet_NaN(), 4));
}

TEST_CASE("fixed format: the exact integer path equals printf for 0-9 decimals at every magnitude",
          "[cli][fixed_format]") {
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> exponent(-14.0, 15.2), unit(0.0, 1.0);
  std::uniform_int_distribution<int> shift(1, 60);
  std::uniform_int_distribution<std::uint64_t> mantissa(0, (std::uint64_t(1) << 53) - 1);
  std::vector<double> v;
  for (int i = 0; i < 60000; ++i) {
    const double x = std::pow(10.0, exponent(rng));
    v.push_back(unit(rng) < 0.5 ? x : -x);
    // Exact binary fractions: ties at some decimal for many of them.
    v.push_back(std::ldexp(static_cast<double>(mantissa(rng) >> shift(rng)), -shift(rng)));
    v.push_back(-std::ldexp(static_cast<double>(i), -(i % 20)));
  }
  // Around the path's limits: |v| near 1e15 and |v|·10^p near 2^64.
  for (int p = 0; p <= 9; ++p) {
    const double lim = std::ldexp(1.0, 64) / std::pow(10.0, p);
    for (double x : {lim, std::nextafter(lim, 0.0), std::nextafter(lim, 1e300), 1e15, std::nextafter(1e15, 0.0)}) {
      v.push_back(x);
      v.push_back(-x);
    }
  }
  std::size_t bad = 0, fast = 0;
  std::string first_bad;
  for (const double x : v)
    for (int p = 0; p <= 9; ++p) {
      std::string s;
      if (magcal::cli::append_fixed_small(s, x, p)) ++fast;
      const std::string ref = printf_fixed(x, p);
      if (ours(x, p) != ref || (!s.empty() && s != ref)) {
        if (bad++ == 0) first_bad = ref + " vs " + ours(x, p) + " (precision " + std::to_string(p) + ")";
      }
    }
  INFO(first_bad);
  CHECK(bad == 0);
  CHECK(fast > v.size() * 10 * 8 / 10);  // most values take the integer path
  std::string s;
  CHECK_FALSE(magcal::cli::append_fixed_small(s, std::numeric_limits<double>::quiet_NaN(), 4));
  CHECK_FALSE(magcal::cli::append_fixed_small(s, 1e15, 4));
  CHECK_FALSE(magcal::cli::append_fixed_small(s, 0.5, 10));
  CHECK(s.empty());
}
