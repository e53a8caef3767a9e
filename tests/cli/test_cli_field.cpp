// magcal field / convert-model, run as a program: output, messages, exit codes,
// and no half-written output files.
#include "cli_support.hpp"

#include <magcal/reference_field.hpp>

#include <nlohmann/json.hpp>


#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace fs = std::filesystem;

using magcal::test::CliRun;
using magcal::test::run_cli;
using magcal::test::scratch_dir;
using magcal::test::slurp;

namespace {

using magcal::test::model_dir;

// Files in a directory whose name starts with prefix (leftover temp files).
int count_prefixed(const fs::path& dir, const std::string& prefix) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind(prefix, 0) == 0) ++n;
  return n;
}

}  // namespace

TEST_CASE("magcal field prints the NOAA test value", "[cli][field]") {
  const CliRun r = run_cli("field --lat 80 --lon 0 --alt 0 --date 2025-01-01");
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  CHECK(r.err.empty());
  CHECK(r.out.find("model wmm2025 (World Magnetic Model WMM-2025)") != std::string::npos);
  CHECK(r.out.find("6521.59") != std::string::npos);   // X 6521.6
  CHECK(r.out.find("54791.50") != std::string::npos);  // Z 54791.5
  CHECK(r.out.find("83.2105") != std::string::npos);   // I 83.21

  const CliRun j = run_cli("field --lat 0 --lon 120 --alt 100000 --date 2027.5 --format json");
  REQUIRE(j.code == 0);
  const auto js = nlohmann::json::parse(j.out);
  CHECK(js["model"] == "wmm2025");
  CHECK(js["north_nT"].get<double>() == Approx(37711.5).margin(0.05));
  CHECK(js["east_nT"].get<double>() == Approx(-148.7).margin(0.05));
  CHECK(js["down_nT"].get<double>() == Approx(-9969.8).margin(0.05));
  CHECK(js["declination_deg"].get<double>() == Approx(-0.23).margin(0.005));
  CHECK(js["total_rate_nT_per_year"].get<double>() == Approx(-9.7).margin(0.05));
  CHECK(js["time_in_range"] == true);

  const CliRun c = run_cli("field --lat -80 --lon 240 --alt 0 --date 2025.0 --format csv --model igrf14");
  REQUIRE(c.code == 0);
  CHECK(c.out.rfind("decimal_year,lat_deg,lon_deg,alt_m,north_nT,east_nT,down_nT,horizontal_nT,total_nT,"
                    "declination_deg,inclination_deg,north_rate_nT_per_year",
                    0) == 0);
}

TEST_CASE("magcal field: errors and exit codes", "[cli][field]") {
  CliRun r = run_cli("field --lat 95 --lon 0 --date 2026-01-01");
  CHECK(r.code == 2);
  CHECK(r.err == "magcal: error: latitude 95 deg is outside [-90, 90]\n");
  r = run_cli("field --lat 45 --lon 0 --date 2026-02-30");
  CHECK(r.code == 2);
  CHECK(r.err == "magcal: error: bad date '2026-02-30': expected YYYY-MM-DD[THH:MM[:SS]] or a decimal year\n");
  r = run_cli("field --lat 45 --lon 0 --date soon");
  CHECK(r.code == 2);
  r = run_cli("field --lat 45 --lon 0 --date 2031-01-01");
  CHECK(r.code == 4);
  CHECK(r.err == "magcal: error: date 2031.000 is outside the validity of model wmm2025 (2025.0 to 2030.0) "
                 "(no bundled model covers it: wmm2025 2025.0 to 2030.0, igrf14 1900.0 to 2030.0; use "
                 "--allow-extrapolation to evaluate anyway)\n");
  CHECK(r.out.empty());
  r = run_cli("field --lat 45 --lon 0 --date 2031-01-01 --allow-extrapolation");
  CHECK(r.code == 0);
  CHECK(r.err.find("magcal: warning: date 2031.000 is outside the validity") == 0);
  CHECK(r.out.find("field") != std::string::npos);
  r = run_cli("field --lat 45 --lon 0 --alt 900000 --date 2026.0");
  CHECK(r.code == 4);
  CHECK(r.err.find("height 900000.0 m is outside the validity of model wmm2025 (-1000 to 850000 m") !=
        std::string::npos);
  const std::string nowhere = (scratch_dir("cli-field") / "no-models-here").string();
  r = run_cli("field --lat 45 --lon 0 --date 2026.0 --model wmm1990 --model-dir '" + nowhere + "'");
  CHECK(r.code == 4);
  CHECK(r.err == "magcal: error: magnetic model 'wmm1990' not found (looked for wmm1990.wmm; searched: " + nowhere +
                     ", " + model_dir() + ")\n");
  // a corrupt model given by path
  const fs::path bad = scratch_dir("cli-field") / "broken.wmm";
  std::ofstream(bad) << "WMMF-2\nName broken\n";
  r = run_cli("field --lat 45 --lon 0 --date 2026.0 --model '" + bad.string() + "'");
  CHECK(r.code == 4);
  CHECK(r.err.rfind("magcal: error: magnetic model 'broken': cannot load " + bad.string() + ": ", 0) == 0);
  r = run_cli("field --lat 45 --date 2026.0");
  CHECK(r.code == 2);
}

TEST_CASE("magcal field --input: batch output and bad lines", "[cli][field]") {
  const fs::path dir = scratch_dir("cli-field") / "batch";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path in = dir / "points.csv", out = dir / "out.csv";
  std::ofstream(in) << "decimal_year,lat_deg,lon_deg,alt_m\n2026.0,45.5,7.25,300\n# comment\n\n2029.5,-89.99,0,0\n"
                       "2025-07-02T12:00,10,-170,1000.5\n";
  CliRun r = run_cli("field --input '" + in.string() + "' -o '" + out.string() + "'");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(r.out.empty());
  std::istringstream s(slurp(out));
  std::string line;
  std::getline(s, line);
  CHECK(line == "decimal_year,lat_deg,lon_deg,alt_m,north_nT,east_nT,down_nT,horizontal_nT,total_nT,"
                "declination_deg,inclination_deg");
  const auto wmm = magcal::ReferenceField::load("wmm2025", {model_dir()});
  std::getline(s, line);
  const auto v = wmm.evaluate(2026.0, 45.5, 7.25, 300);
  char expect[256];
  std::snprintf(expect, sizeof expect, "2026,45.5,7.25,300,%.4f,%.4f,%.4f,%.4f,%.4f,%.6f,%.6f", v.ned_nT.x(),
                v.ned_nT.y(), v.ned_nT.z(), v.horizontal_nT, v.total_nT, v.declination_deg, v.inclination_deg);
  CHECK(line == expect);
  int rows = 1;
  while (std::getline(s, line)) ++rows;
  CHECK(rows == 3);
  CHECK(count_prefixed(dir, "out.csv.tmp") == 0);

  // to stdout without -o
  r = run_cli("field --input '" + in.string() + "'");
  CHECK(r.code == 0);
  CHECK(r.out == slurp(out));

  const std::string before = slurp(out);
  SECTION("a bad number: exact file:line:column; the old output is untouched, no temp file") {
    std::ofstream(in) << "decimal_year,lat_deg,lon_deg,alt_m\n2026.0,45.5,7.25,300\n2026.0,45.0,abc,0\n";
    r = run_cli("field --input '" + in.string() + "' -o '" + out.string() + "'");
    CHECK(r.code == 3);
    CHECK(r.err == "magcal: error: " + in.string() + ":3:13: expected lon_deg (a number), got 'abc'\n");
  }
  SECTION("too few columns") {
    std::ofstream(in) << "2026.0,45.5,7.25\n";
    r = run_cli("field --input '" + in.string() + "' -o '" + out.string() + "'");
    CHECK(r.code == 3);
    CHECK(r.err == "magcal: error: " + in.string() +
                       ":1:17: expected 4 columns decimal_year,lat_deg,lon_deg,alt_m; missing alt_m\n");
  }
  SECTION("too many columns") {
    std::ofstream(in) << "2026.0,45.5,7.25,0,9\n";
    r = run_cli("field --input '" + in.string() + "' -o '" + out.string() + "'");
    CHECK(r.code == 3);
    CHECK(r.err == "magcal: error: " + in.string() +
                       ":1:20: expected 4 columns decimal_year,lat_deg,lon_deg,alt_m; found more\n");
  }
  SECTION("latitude out of range") {
    std::ofstream(in) << "2026.0,-90.5,7.25,0\n";
    r = run_cli("field --input '" + in.string() + "' -o '" + out.string() + "'");
    CHECK(r.code == 3);
    CHECK(r.err == "magcal: error: " + in.string() + ":1:8: latitude -90.5 deg is outside [-90, 90]\n");
  }
  SECTION("bad date") {
    std::ofstream(in) << "2026.0,45,7.25,0\n2026-02-30,45,7.25,0\n";
    r = run_cli("field --input '" + in.string() + "' -o '" + out.string() + "'");
    CHECK(r.code == 3);
    CHECK(r.err == "magcal: error: " + in.string() +
                       ":2:1: expected decimal_year (a decimal year or YYYY-MM-DD), got '2026-02-30'\n");
  }
  SECTION("outside the model's time range") {
    std::ofstream(in) << "2026.0,45,7.25,0\n2024.5,45,7.25,0\n";
    r = run_cli("field --input '" + in.string() + "' -o '" + out.string() + "'");
    CHECK(r.code == 4);
    CHECK(r.err == "magcal: error: " + in.string() +
                       ":2:1: date 2024.500 is outside the validity of model wmm2025 (2025.0 to 2030.0) "
                       "(model igrf14 covers it: use --model igrf14)\n");
    const CliRun ok = run_cli("field --input '" + in.string() + "' -o '" + (dir / "x.csv").string() + "' --allow-extrapolation");
    CHECK(ok.code == 0);
    CHECK(ok.err.find("magcal: warning: 1 point(s) outside the model's validity") == 0);
    fs::remove(dir / "x.csv");
  }
  SECTION("outside the model's height range, to stdout: the alt_m column, nothing printed") {
    std::ofstream(in) << "2026.0,45,7.25,0\n2026.5, 45, 7.25,  900000\n";
    r = run_cli("field --input '" + in.string() + "'");
    CHECK(r.code == 4);
    CHECK(r.err == "magcal: error: " + in.string() +
                       ":2:20: height 900000.0 m is outside the validity of model wmm2025 (-1000 to 850000 m above the WGS84 ellipsoid) "
                       "(use --allow-extrapolation to evaluate anyway)\n");
    CHECK(r.out.empty());
  }
  SECTION("a bad line late in the file, to stdout: nothing printed") {
    std::ofstream o(in);
    for (int i = 0; i < 5000; ++i) o << "2026.0,45,7.25," << i << "\n";
    o << "2026.0,45,7.25,high\n";
    o.close();
    r = run_cli("field --input '" + in.string() + "'");
    CHECK(r.code == 3);
    CHECK(r.err == "magcal: error: " + in.string() + ":5001:16: expected alt_m (a number), got 'high'\n");
    CHECK(r.out.empty());
  }
  CHECK(slurp(out) == before);
  CHECK(count_prefixed(dir, "out.csv.tmp") == 0);
  CHECK(count_prefixed(dir, "x.csv") == 0);
}

TEST_CASE("A failed batch run creates no output file", "[cli][field]") {
  const fs::path dir = scratch_dir("cli-field") / "batch-new";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "p.csv") << "2026.0,45,7.25,0\n2026.0,45,7.25,x\n";
  const CliRun r = run_cli("field --input '" + (dir / "p.csv").string() + "' -o '" + (dir / "o.csv").string() + "'");
  CHECK(r.code == 3);
  CHECK(fs::directory_iterator(dir) != fs::directory_iterator());
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) (void)e, ++files;
  CHECK(files == 1);  // only the input
}

TEST_CASE("magcal convert-model reproduces the committed models", "[cli][convert_model]") {
  const fs::path dir = scratch_dir("cli-field") / "convert";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path raw = magcal::test::source_dir() / "data" / "magnetic" / "raw";
  CliRun r = run_cli("convert-model '" + (raw / "IGRF14.shc").string() + "' -o '" + (dir / "igrf14.wmm").string() + "'");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(slurp(dir / "igrf14.wmm") == slurp(fs::path(model_dir()) / "igrf14.wmm"));
  CHECK(slurp(dir / "igrf14.wmm.cof") == slurp(fs::path(model_dir()) / "igrf14.wmm.cof"));
  // the converted copy is usable by path
  r = run_cli("field --lat 0 --lon 0 --date 1950 --model '" + (dir / "igrf14.wmm").string() + "'");
  CHECK(r.code == 0);
  // bad input: exit 3 with a location, nothing written
  std::ofstream(dir / "bad.COF") << "2025.0 WMM-2025 11/13/2024\n  1  0  -29351.8 0.0 12.0\n";
  r = run_cli("convert-model '" + (dir / "bad.COF").string() + "' -o '" + (dir / "bad.wmm").string() + "'");
  CHECK(r.code == 3);
  CHECK(r.err == "magcal: error: " + (dir / "bad.COF").string() +
                     ":2:1: expected 6 fields 'n m g h gdot hdot', got 5\n");
  CHECK(!fs::exists(dir / "bad.wmm"));
  CHECK(!fs::exists(dir / "bad.wmm.cof"));
}
