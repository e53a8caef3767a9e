// append_fixed (fixed_format.hpp, the heading trace's number formatting) gives
// exactly the text of printf("%.*f") in the C locale.
#include "fixed_format.hpp"

#include <catch2/catch.hpp>

#include <cmath>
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
