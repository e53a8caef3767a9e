// ReferenceField: NOAA's WMM2025 test values, IGRF-14 against an independent
// evaluator, validity flags and every error path.
#include "test_support.hpp"

#include <magcal/reference_field.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using magcal::FieldValue;
using magcal::ReferenceField;
using magcal::ReferenceFieldError;

namespace {

using magcal::test::model_dir;

std::string load_error_of(const std::string& name, const std::vector<std::string>& dirs) {
  try {
    (void)ReferenceField::load(name, dirs);
  } catch (const ReferenceFieldError& e) {
    return e.what();
  }
  return "(no error)";
}

// Rounds as the NOAA table does (to 0.1 nT / 0.01 deg), half away from zero.
double round_to(double x, double step) { return std::round(x / step) * step; }

}  // namespace

TEST_CASE("WMM2025 reproduces all 12 rows of NOAA's test values", "[reference_field]") {
  const ReferenceField wmm = ReferenceField::load("wmm2025", {model_dir()});
  std::ifstream in(magcal::test::source_dir() / "data" / "magnetic" / "raw" / "WMM2025_TEST_VALUES.txt");
  REQUIRE(in);
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::vector<double> v;
    std::string tok;
    while (s >> tok) v.push_back(tok == "NaN" ? std::nan("") : std::stod(tok));
    REQUIRE(v.size() == 19);
    ++rows;
    const FieldValue f = wmm.evaluate(v[0], v[2], v[3], v[1] * 1000.0);
    INFO("row " << rows << ": " << line);
    CHECK(f.time_in_range);
    CHECK(f.height_in_range);
    // Each computed value, rounded like the table, must equal the table entry
    // (a tiny slack for table values that sit on a rounding boundary).
    const double nT = 0.1, deg = 0.01;
    CHECK(std::fabs(f.ned_nT.x() - v[4]) <= 0.5 * nT + 1e-6);
    CHECK(std::fabs(f.ned_nT.y() - v[5]) <= 0.5 * nT + 1e-6);
    CHECK(std::fabs(f.ned_nT.z() - v[6]) <= 0.5 * nT + 1e-6);
    CHECK(std::fabs(f.horizontal_nT - v[7]) <= 0.5 * nT + 1e-6);
    CHECK(std::fabs(f.total_nT - v[8]) <= 0.5 * nT + 1e-6);
    CHECK(std::fabs(f.inclination_deg - v[9]) <= 0.5 * deg + 1e-9);
    CHECK(std::fabs(f.declination_deg - v[10]) <= 0.5 * deg + 1e-9);
    CHECK(round_to(f.ned_nT.x(), nT) == Approx(v[4]).margin(1e-9));
    CHECK(round_to(f.total_nT, nT) == Approx(v[8]).margin(1e-9));
    CHECK(std::fabs(f.ned_rate_nT_per_year.x() - v[12]) <= 0.5 * nT + 1e-6);
    CHECK(std::fabs(f.ned_rate_nT_per_year.y() - v[13]) <= 0.5 * nT + 1e-6);
    CHECK(std::fabs(f.ned_rate_nT_per_year.z() - v[14]) <= 0.5 * nT + 1e-6);
    CHECK(std::fabs(f.horizontal_rate_nT_per_year - v[15]) <= 0.5 * nT + 1e-6);
    CHECK(std::fabs(f.total_rate_nT_per_year - v[16]) <= 0.5 * nT + 1e-6);
    CHECK(std::fabs(f.inclination_rate_deg_per_year - v[17]) <= 0.5 * deg + 1e-9);
    CHECK(std::fabs(f.declination_rate_deg_per_year - v[18]) <= 0.5 * deg + 1e-9);
  }
  CHECK(rows == 12);
}

TEST_CASE("IGRF-14 matches an independent evaluator at 120 points", "[reference_field]") {
  const ReferenceField igrf = ReferenceField::load("igrf14", {model_dir()});
  std::ifstream in(magcal::test::source_dir() / "tests" / "data" / "igrf14_vectors.csv");
  REQUIRE(in);
  std::string line;
  int rows = 0;
  double worst_nT = 0, worst_deg = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("decimal_year", 0) == 0) continue;
    std::vector<double> v;
    std::stringstream s(line);
    std::string tok;
    while (std::getline(s, tok, ',')) v.push_back(std::stod(tok));
    REQUIRE(v.size() == 11);
    ++rows;
    const FieldValue f = igrf.evaluate(v[0], v[1], v[2], v[3]);
    INFO(line);
    CHECK(f.time_in_range);
    CHECK(f.height_in_range);
    const double dn[5] = {f.ned_nT.x() - v[4], f.ned_nT.y() - v[5], f.ned_nT.z() - v[6], f.horizontal_nT - v[7],
                          f.total_nT - v[8]};
    for (double d : dn) {
      CHECK(std::fabs(d) <= 0.01);
      worst_nT = std::fmax(worst_nT, std::fabs(d));
    }
    // Declination is undefined where H ≈ 0; none of the points is there.
    const double dd = std::remainder(f.declination_deg - v[9], 360.0), di = f.inclination_deg - v[10];
    CHECK(std::fabs(dd) <= 1e-4);
    CHECK(std::fabs(di) <= 1e-4);
    worst_deg = std::fmax(worst_deg, std::fmax(std::fabs(dd), std::fabs(di)));
  }
  CHECK(rows >= 100);
  WARN("IGRF-14 vs independent evaluator: worst " << worst_nT << " nT, " << worst_deg << " deg over " << rows
                                                  << " points");
}

TEST_CASE("ReferenceField reports metadata and validity", "[reference_field]") {
  const ReferenceField wmm = ReferenceField::load("wmm2025", {"/nonexistent-first", model_dir()});
  CHECK(wmm.name() == "wmm2025");
  CHECK(wmm.description() == "World Magnetic Model WMM-2025");
  CHECK(wmm.release_date() == "2024-11-13");
  CHECK(wmm.min_year() == 2025.0);
  CHECK(wmm.max_year() == 2030.0);
  CHECK(wmm.min_height_m() == -1000.0);
  CHECK(wmm.max_height_m() == 850000.0);
  CHECK(wmm.degree() == 12);
  const ReferenceField igrf = ReferenceField::load((fs::path(model_dir()) / "igrf14.wmm").string(), {});
  CHECK(igrf.name() == "igrf14");
  CHECK(igrf.min_year() == 1900.0);
  CHECK(igrf.max_year() == 2030.0);
  CHECK(igrf.degree() == 13);

  const FieldValue late = wmm.evaluate(2031.0, 45.0, 10.0, 0.0);
  CHECK_FALSE(late.time_in_range);
  CHECK(late.height_in_range);
  CHECK(std::isfinite(late.total_nT));
  const FieldValue early = wmm.evaluate(2024.9, 45.0, 10.0, 0.0);
  CHECK_FALSE(early.time_in_range);
  const FieldValue high = wmm.evaluate(2026.0, 45.0, 10.0, 900e3);
  CHECK(high.time_in_range);
  CHECK_FALSE(high.height_in_range);
  const FieldValue low = wmm.evaluate(2026.0, 45.0, 10.0, -1500.0);
  CHECK_FALSE(low.height_in_range);
  const FieldValue edge = wmm.evaluate(2030.0, 45.0, 10.0, 850e3);
  CHECK(edge.time_in_range);
  CHECK(edge.height_in_range);

  // NED components and derived values agree; down is positive in the north.
  const FieldValue v = wmm.evaluate(2026.0, 52.0, -1.0, 100.0);
  CHECK(v.ned_nT.z() > 0);
  CHECK(v.horizontal_nT == Approx(std::hypot(v.ned_nT.x(), v.ned_nT.y())).epsilon(1e-12));
  CHECK(v.total_nT == Approx(v.ned_nT.norm()).epsilon(1e-12));
  CHECK(v.declination_deg == Approx(std::atan2(v.ned_nT.y(), v.ned_nT.x()) * 180.0 / M_PI).epsilon(1e-12));
  CHECK(v.inclination_deg == Approx(std::atan2(v.ned_nT.z(), v.horizontal_nT) * 180.0 / M_PI).epsilon(1e-12));
  // The rate is the time derivative (the WMM is linear in time).
  const FieldValue v2 = wmm.evaluate(2027.0, 52.0, -1.0, 100.0);
  CHECK((v2.ned_nT - v.ned_nT - v.ned_rate_nT_per_year).norm() < 1e-6);
}

TEST_CASE("ReferenceField errors name the model and the directories searched", "[reference_field]") {
  const std::string a = "/nonexistent/dir-a", b = (magcal::test::tmp_dir() / "empty-models").string();
  fs::create_directories(b);
  const std::string missing = load_error_of("wmm1999", {a, b});
  CHECK(missing == "magnetic model 'wmm1999' not found (looked for wmm1999.wmm; searched: " + a + ", " + b + ")");
  CHECK(load_error_of("igrf14", {}) == "magnetic model 'igrf14' not found (looked for igrf14.wmm; no model directories given)");
  CHECK(load_error_of("", {a}).find("empty model name") != std::string::npos);
  CHECK(load_error_of("/nonexistent/x.wmm", {}) == "magnetic model '/nonexistent/x.wmm': no such file");
  CHECK(load_error_of("some/dir/x.txt", {}).find("must name a .wmm file") != std::string::npos);

  const fs::path dir = magcal::test::tmp_dir() / "corrupt-models";
  fs::create_directories(dir);
  const fs::path src = fs::path(model_dir());
  SECTION("truncated coefficient file") {
    fs::copy_file(src / "wmm2025.wmm", dir / "wmm2025.wmm", fs::copy_options::overwrite_existing);
    std::ifstream cof(src / "wmm2025.wmm.cof", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(cof)), std::istreambuf_iterator<char>());
    std::ofstream(dir / "wmm2025.wmm.cof", std::ios::binary).write(bytes.data(), 1000);
    const std::string e = load_error_of("wmm2025", {dir.string()});
    INFO(e);
    CHECK(e.rfind("magnetic model 'wmm2025': cannot load " + (dir / "wmm2025.wmm").string() + ": ", 0) == 0);
    CHECK(e.find("searched: " + dir.string()) != std::string::npos);
  }
  SECTION("coefficient file missing") {
    fs::copy_file(src / "igrf14.wmm", dir / "igrf14.wmm", fs::copy_options::overwrite_existing);
    fs::remove(dir / "igrf14.wmm.cof");
    const std::string e = load_error_of("igrf14", {dir.string(), model_dir()});
    INFO(e);
    CHECK(e.find("cannot load") != std::string::npos);  // the first hit is used, not skipped
    CHECK(e.find(model_dir()) != std::string::npos);
  }
  SECTION("garbage .wmm") {
    std::ofstream(dir / "junk.wmm") << "this is not a model\n";
    const std::string e = load_error_of("junk", {dir.string()});
    INFO(e);
    CHECK(e.rfind("magnetic model 'junk': cannot load", 0) == 0);
  }
  SECTION("wrong ID in .cof") {
    fs::copy_file(src / "wmm2025.wmm", dir / "wmm2025.wmm", fs::copy_options::overwrite_existing);
    std::ifstream cof(src / "wmm2025.wmm.cof", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(cof)), std::istreambuf_iterator<char>());
    bytes[0] = 'X';
    std::ofstream(dir / "wmm2025.wmm.cof", std::ios::binary) << bytes;
    CHECK(load_error_of("wmm2025", {dir.string()}).find("cannot load") != std::string::npos);
  }
  SECTION("no validity limits") {
    std::ifstream in(src / "wmm2025.wmm");
    std::ofstream out(dir / "wmm2025.wmm");
    std::string l;
    while (std::getline(in, l))
      if (l.rfind("MinTime", 0) != 0) out << l << "\n";
    out.close();
    fs::copy_file(src / "wmm2025.wmm.cof", dir / "wmm2025.wmm.cof", fs::copy_options::overwrite_existing);
    CHECK(load_error_of("wmm2025", {dir.string()}).find("lacks a valid MinTime") != std::string::npos);
  }
}

TEST_CASE("ReferenceField rejects latitudes outside [-90, 90] and non-finite input", "[reference_field]") {
  const ReferenceField wmm = ReferenceField::load("wmm2025", {model_dir()});
  CHECK_THROWS_WITH(wmm.evaluate(2026.0, 90.5, 0.0, 0.0),
                    "magnetic model 'wmm2025': latitude 90.5 deg is outside [-90, 90]");
  CHECK_THROWS_AS(wmm.evaluate(2026.0, -91.0, 0.0, 0.0), ReferenceFieldError);
  CHECK_THROWS_AS(wmm.evaluate(2026.0, std::nan(""), 0.0, 0.0), ReferenceFieldError);
  CHECK_THROWS_AS(wmm.evaluate(std::nan(""), 0.0, 0.0, 0.0), ReferenceFieldError);
  CHECK_THROWS_AS(wmm.evaluate(2026.0, 0.0, HUGE_VAL, 0.0), ReferenceFieldError);
  CHECK(std::isfinite(wmm.evaluate(2026.0, 90.0, 0.0, 0.0).total_nT));
  CHECK(std::isfinite(wmm.evaluate(2026.0, -90.0, 0.0, 0.0).total_nT));
}
