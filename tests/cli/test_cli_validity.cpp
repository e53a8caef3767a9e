// `magcal calibrate` on a log whose date is outside the magnetic model's validity
// (issue #5): the documented behaviour (README "Magnetic models": WMM2025 is valid
// 2025.0–2030.0; outside it magcal stops with exit code 4 unless
// --allow-extrapolation, which evaluates anyway with one warning). The logs are the
// shipped sample walk (data/samples/dangling_walk.csv, 2026.41) with the
// decimal_year column rewritten.
#include "cli_support.hpp"

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#ifdef MAGCAL_CLI

namespace fs = std::filesystem;
using magcal::test::run_cli;
using magcal::test::slurp;

namespace {

/// Copies the sample walk to `out`, with the column `column_name` set to `value`
/// from data row `first_row` on (1-based, the header is line 1, so data row k is
/// line k + 1). @return the 1-based character column of that field in row first_row
long write_walk_with(const fs::path& out, const std::string& column_name, const std::string& value,
                     long first_row = 1) {
  std::ifstream in(magcal::test::source_dir() / "data/samples/dangling_walk.csv");
  REQUIRE(in.good());
  std::ofstream o(out, std::ios::binary);
  std::string line;
  REQUIRE(std::getline(in, line));
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) names.push_back(c);
  }
  std::size_t col = names.size();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == column_name) col = i;
  REQUIRE(col < names.size());
  o << line << "\n";
  long row = 0, column = 0;
  while (std::getline(in, line)) {
    ++row;
    if (row < first_row) { o << line << "\n"; continue; }
    std::stringstream ss(line);
    std::string c, rebuilt;
    for (std::size_t i = 0; std::getline(ss, c, ','); ++i) {
      if (i) rebuilt += ",";
      if (i == col && row == first_row) column = static_cast<long>(rebuilt.size()) + 1;  // ASCII
      rebuilt += i == col ? value : c;
    }
    o << rebuilt << "\n";
  }
  REQUIRE(row > 1000);
  return column;
}

long write_walk_with_year(const fs::path& out, const std::string& year, long first_row = 1) {
  return write_walk_with(out, "decimal_year", year, first_row);
}

}  // namespace

TEST_CASE("magcal calibrate: a log dated before the model's validity is an error naming file, line and column",
          "[cli][validity]") {
  const fs::path d = magcal::test::fresh_dir("cli_validity_before");
  const fs::path log = d / "walk_2024.csv", params = d / "params.json";
  const long column = write_walk_with_year(log, "2024.5");
  REQUIRE(column > 1);
  const magcal::test::CliRun r = run_cli("calibrate " + log.string() + " -o " + params.string());
  INFO(r.err);
  CHECK(r.code == 4);  // exit_model
  CHECK(r.err == "magcal: error: " + log.string() + ":2:" + std::to_string(column) +
                     ": date 2024.500 is outside the validity of model wmm2025 (2025.0 to 2030.0) "
                     "(use --allow-extrapolation to evaluate anyway)\n");
  CHECK_FALSE(fs::exists(params));
}

TEST_CASE("magcal calibrate: a date leaving the validity mid-log is an error at that line, output untouched",
          "[cli][validity]") {
  const fs::path d = magcal::test::fresh_dir("cli_validity_midlog");
  const fs::path log = d / "walk_2031.csv", params = d / "params.json";
  const long column = write_walk_with_year(log, "2031.25", 500);  // data row 500 = line 501
  {
    std::ofstream o(params);
    o << "previous\n";
  }
  const magcal::test::CliRun r = run_cli("calibrate " + log.string() + " -o " + params.string());
  INFO(r.err);
  CHECK(r.code == 4);
  CHECK(r.err == "magcal: error: " + log.string() + ":501:" + std::to_string(column) +
                     ": date 2031.250 is outside the validity of model wmm2025 (2025.0 to 2030.0) "
                     "(use --allow-extrapolation to evaluate anyway)\n");
  CHECK(slurp(params) == "previous\n");  // an existing output is left as it was
}

TEST_CASE("magcal calibrate --allow-extrapolation: one warning, then calibrates", "[cli][validity]") {
  const fs::path d = magcal::test::fresh_dir("cli_validity_allowed");
  const fs::path log = d / "walk_2024.csv", params = d / "params.json";
  const long column = write_walk_with_year(log, "2024.5");
  const magcal::test::CliRun r =
      run_cli("calibrate " + log.string() + " -o " + params.string() + " --allow-extrapolation");
  INFO(r.err);
  const std::string warning = "magcal: warning: " + log.string() + ":2:" + std::to_string(column) +
                              ": date 2024.500 is outside the validity of model wmm2025 (2025.0 to 2030.0) "
                              "(extrapolated: --allow-extrapolation)\n";
  CHECK(r.err.find(warning) != std::string::npos);
  // Exactly one such warning, not one per sample.
  CHECK(r.err.find("outside the validity", r.err.find(warning) + warning.size()) == std::string::npos);
  CHECK(r.code == 0);
  CHECK(fs::exists(params));
  CHECK_FALSE(magcal::test::has_nan(slurp(params)));
}

TEST_CASE("magcal calibrate: a height outside the model's validity names the alt_m column",
          "[cli][validity]") {
  const fs::path d = magcal::test::fresh_dir("cli_validity_height");
  const fs::path log = d / "walk_high.csv", params = d / "params.json";
  const long column = write_walk_with(log, "alt_m", "900000", 7);  // data row 7 = line 8
  const magcal::test::CliRun r = run_cli("calibrate " + log.string() + " -o " + params.string());
  INFO(r.err);
  CHECK(r.code == 4);
  CHECK(r.err == "magcal: error: " + log.string() + ":8:" + std::to_string(column) +
                     ": height 900000.0 m is outside the validity of model wmm2025 (-1000 to 850000 m above the WGS84 ellipsoid) "
                     "(use --allow-extrapolation to evaluate anyway)\n");
  CHECK_FALSE(fs::exists(params));
}

TEST_CASE("magcal calibrate --date outside the validity: FILE:LINE, no column (the date is not in the file)",
          "[cli][validity]") {
  const fs::path d = magcal::test::fresh_dir("cli_validity_option");
  const fs::path log = magcal::test::source_dir() / "data/samples/dangling_walk.csv", params = d / "params.json";
  const magcal::test::CliRun r =
      run_cli("calibrate " + log.string() + " --date 2024-07-01 -o " + params.string());
  INFO(r.err);
  CHECK(r.code == 4);
  CHECK(r.err.find("magcal: error: " + log.string() + ":2: date 2024.") != std::string::npos);
  CHECK_FALSE(fs::exists(params));
}

TEST_CASE("magcal monitor: a date leaving the validity mid-log is an error at that field, one warning if allowed",
          "[cli][validity]") {
  const fs::path d = magcal::test::fresh_dir("cli_validity_monitor");
  const fs::path log = d / "walk_2031.csv", events = d / "events.jsonl";
  const long column = write_walk_with_year(log, "2031.25", 500);  // data row 500 = line 501
  const std::string where = log.string() + ":501:" + std::to_string(column) +
                            ": date 2031.250 is outside the validity of model wmm2025 (2025.0 to 2030.0)";
  magcal::test::CliRun r = run_cli("monitor " + log.string() + " -o " + events.string() + " -q");
  CHECK(r.code == 4);
  CHECK(r.err == "magcal: error: " + where + " (use --allow-extrapolation to evaluate anyway)\n");
  CHECK_FALSE(fs::exists(events));
  r = run_cli("monitor " + log.string() + " -o " + events.string() + " -q --allow-extrapolation");
  CHECK(r.code == 0);
  CHECK(r.err == "magcal: warning: " + where + "; extrapolating\n");
}

#endif  // MAGCAL_CLI
