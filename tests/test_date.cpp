#include "magcal/date.hpp"
#include "test_support.hpp"

#include <cstring>

using namespace magcal;

static bool parse(const char* s, double& y) { return parse_iso_date(s, std::strlen(s), y); }

TEST_CASE("decimal years", "[date]") {
  CHECK(decimal_year(2025, 1, 1) == 2025.0);
  CHECK(decimal_year(2025, 7, 2, 12 * 3600.0) == Approx(2025.5).epsilon(1e-15));
  CHECK(decimal_year(2024, 12, 31, 86399.0) < 2025.0);
  CHECK(decimal_year(2024, 3, 1) == Approx(2024.0 + 60.0 / 366.0));
  CHECK(decimal_year(2100, 3, 1) == Approx(2100.0 + 59.0 / 365.0));
  CHECK(decimal_year(2000, 3, 1) == Approx(2000.0 + 60.0 / 366.0));
}

TEST_CASE("ISO date parsing", "[date]") {
  double y = 0;
  REQUIRE(parse("2026-06-01", y));
  CHECK(y == Approx(decimal_year(2026, 6, 1)));
  REQUIRE(parse("2026-06-01T06:00:00Z", y));
  CHECK(y == Approx(decimal_year(2026, 6, 1, 21600.0)));
  REQUIRE(parse("2026-06-01 06:00", y));
  REQUIRE(parse("2026-06-01T06:00:30.5", y));
  CHECK(y == Approx(decimal_year(2026, 6, 1, 21630.5)));
  for (const char* bad : {"", "2026", "2026-13-01", "2026-02-29", "2026-06-31", "26-06-01",
                          "2026-06-01T", "2026-06-01T25:00", "2026-06-01x", "2026/06/01",
                          "2026-06-01T06:00:00.", "-2026-06-01"}) {
    INFO(bad);
    CHECK_FALSE(parse(bad, y));
  }
  REQUIRE(parse("2024-02-29", y));
}
