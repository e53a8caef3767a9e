// `magcal calibrate` on a log whose date is outside the magnetic model's validity
// (issue #5): the documented behaviour (README "Magnetic models": WMM2025 is valid
// 2025.0–2030.0; outside it magcal stops with exit code 4 unless
// --allow-extrapolation, which evaluates anyway with one warning). The default model
// "auto" (issue #13 item 6) takes IGRF-14 (1900.0–2030.0) where WMM2025 does not
// cover the first record's date, and says so; heading and monitor --params use the
// params file's model (issue #15 item 5). The logs are the shipped sample walk
// (data/samples/dangling_walk.csv, 2026.41) with the decimal_year column rewritten.
#include "cli_support.hpp"

#include <nlohmann/json.hpp>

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

/// The hint for a date outside every bundled model.
const std::string kNoModel =
    "(no bundled model covers it: wmm2025 2025.0 to 2030.0, igrf14 1900.0 to 2030.0; use --allow-extrapolation "
    "to evaluate anyway)\n";

}  // namespace

TEST_CASE("magcal calibrate --model wmm2025: a log dated before the model's validity is an error naming file, "
          "line, column and the model that covers it",
          "[cli][validity]") {
  const fs::path d = magcal::test::fresh_dir("cli_validity_before");
  const fs::path log = d / "walk_2024.csv", params = d / "params.json";
  const long column = write_walk_with_year(log, "2024.5");
  REQUIRE(column > 1);
  const magcal::test::CliRun r = run_cli("calibrate " + log.string() + " -o " + params.string() + " --model wmm2025");
  INFO(r.err);
  CHECK(r.code == 4);  // exit_model
  // IGRF-14 covers 2024.5: the hint names it, not --allow-extrapolation.
  CHECK(r.err == "magcal: error: " + log.string() + ":2:" + std::to_string(column) +
                     ": date 2024.500 is outside the validity of model wmm2025 (2025.0 to 2030.0) "
                     "(model igrf14 covers it: use --model igrf14)\n");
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
                     ": date 2031.250 is outside the validity of model wmm2025 (2025.0 to 2030.0) " + kNoModel);
  CHECK(slurp(params) == "previous\n");  // an existing output is left as it was
}

TEST_CASE("magcal calibrate --allow-extrapolation: one warning, then calibrates", "[cli][validity]") {
  const fs::path d = magcal::test::fresh_dir("cli_validity_allowed");
  const fs::path log = d / "walk_2024.csv", params = d / "params.json";
  const long column = write_walk_with_year(log, "2024.5");
  const magcal::test::CliRun r =
      run_cli("calibrate " + log.string() + " -o " + params.string() + " --model wmm2025 --allow-extrapolation");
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
      run_cli("calibrate " + log.string() + " --date 2024-07-01 --model wmm2025 -o " + params.string());
  INFO(r.err);
  CHECK(r.code == 4);
  CHECK(r.err.find("magcal: error: " + log.string() + ":2: date 2024.") != std::string::npos);
  CHECK(r.err.find("(model igrf14 covers it: use --model igrf14)") != std::string::npos);
  CHECK_FALSE(fs::exists(params));
  // The default model decides on --date as on the log's column.
  const magcal::test::CliRun a = run_cli("calibrate " + log.string() + " --date 2024-07-01 -o " + params.string());
  INFO(a.err);
  CHECK(a.code != 4);
  CHECK(a.err.find("magcal: reference field: igrf14 (the log's date 2024.") == 0);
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
  CHECK(r.err == "magcal: error: " + where + " " + kNoModel);
  CHECK_FALSE(fs::exists(events));  // no event before line 501: the file is not created
  r = run_cli("monitor " + log.string() + " -o " + events.string() + " -q --allow-extrapolation");
  CHECK(r.code == 0);
  CHECK(r.err == "magcal: warning: " + where + "; extrapolating\n");
}

TEST_CASE("magcal default model: a 2016 and a 2021 log need no flag (IGRF-14, said), in calibrate, heading, "
          "monitor and field",
          "[cli][validity]") {
  const fs::path d = magcal::test::fresh_dir("cli_validity_auto");
  for (const std::string year : {"2016.41", "2021.5"}) {
    const std::string shown = year == "2016.41" ? "2016.410" : "2021.500";
    const std::string note = "magcal: reference field: igrf14 (the log's date " + shown + " is before wmm2025's 2025.0)\n";
    const fs::path log = d / ("walk_" + year + ".csv"), params = d / ("params_" + year + ".json");
    write_walk_with_year(log, year);
    // calibrate: IGRF-14, said on stderr and recorded in the params file. The
    // walk was simulated with the 2026 field, so the checks may reject it (exit 5
    // with --force writing the file); what matters here is that no model error stops it.
    magcal::test::CliRun r = run_cli("calibrate " + log.string() + " -o " + params.string() + " --force");
    INFO(year << ": " << r.err);
    CHECK((r.code == 0 || r.code == 5));
    CHECK(r.err.find(note) == 0);
    CHECK(r.err.find("outside the validity") == std::string::npos);
    REQUIRE(fs::exists(params));
    const auto doc = nlohmann::json::parse(slurp(params));
    CHECK(doc.at("reference_field").at("model") == "igrf14");
    const std::string force = doc.at("passed").get<bool>() ? "" : " --force";
    // heading: the params file's model (igrf14), no note needed.
    r = run_cli("heading " + log.string() + " --params " + params.string() + " -o " + (d / "trace.csv").string() +
                " -q" + force);
    CHECK(r.code == 0);
    CHECK(r.err.empty());
    // monitor without params: auto on the first record, said.
    r = run_cli("monitor " + log.string() + " -o " + (d / "events.jsonl").string());
    CHECK(r.code == 0);
    CHECK(r.err.find(note) == 0);
    // An explicit --model wmm2025 is honoured: it fails, naming igrf14, not extrapolation.
    r = run_cli("calibrate " + log.string() + " -o " + (d / "x.json").string() + " --model wmm2025");
    CHECK(r.code == 4);
    CHECK(r.err.find("date " + shown + " is outside the validity of model wmm2025 (2025.0 to 2030.0) "
                     "(model igrf14 covers it: use --model igrf14)\n") != std::string::npos);
    CHECK(r.err.find("allow-extrapolation") == std::string::npos);
    CHECK_FALSE(fs::exists(d / "x.json"));
    r = run_cli("heading " + log.string() + " --params " + params.string() + " -o " + (d / "t2.csv").string() +
                " -q --model wmm2025" + force);
    CHECK(r.code == 4);
    CHECK(r.err.find("(model igrf14 covers it: use --model igrf14)") != std::string::npos);
  }
  // field: the single point and the batch file choose on their date.
  magcal::test::CliRun r = run_cli("field --lat 45.218 --lon 5.807 --alt 220 --date 2016-05-31");
  CHECK(r.code == 0);
  CHECK(r.err == "magcal: reference field: igrf14 (the date 2016.413 is before wmm2025's 2025.0)\n");
  CHECK(r.out.find("igrf14") != std::string::npos);
  r = run_cli("field --lat 45.218 --lon 5.807 --date 2016-05-31 --model wmm2025");
  CHECK(r.code == 4);
  CHECK(r.err == "magcal: error: date 2016.413 is outside the validity of model wmm2025 (2025.0 to 2030.0) "
                 "(model igrf14 covers it: use --model igrf14)\n");
  // Outside every model: stops, naming the models and their validity.
  r = run_cli("field --lat 45 --lon 0 --date 1890-01-01");
  CHECK(r.code == 4);
  CHECK(r.err == "magcal: error: date 1890.000 is outside the validity of model igrf14 (1900.0 to 2030.0) " + kNoModel);
  const fs::path log = d / "walk_1890.csv";
  const long column = write_walk_with_year(log, "1890.5");
  r = run_cli("calibrate " + log.string() + " -o " + (d / "x.json").string());
  CHECK(r.code == 4);
  CHECK(r.err == "magcal: error: " + log.string() + ":2:" + std::to_string(column) +
                     ": date 1890.500 is outside the validity of model igrf14 (1900.0 to 2030.0) " + kNoModel);
}

TEST_CASE("magcal heading / monitor --params: the params file's model, and a failed calibration is refused "
          "unless --force",
          "[cli][validity]") {
  const fs::path d = magcal::test::fresh_dir("cli_validity_params");
  const fs::path walk = magcal::test::source_dir() / "data/samples/dangling_walk.csv";
  const fs::path params = d / "params.json", old_log = d / "walk_2016.csv", trace = d / "trace.csv";
  REQUIRE(run_cli("calibrate " + walk.string() + " -o " + params.string() + " -q").code == 0);
  write_walk_with_year(old_log, "2016.41");
  // The calibration was made with wmm2025 (recorded): heading applies it with that
  // model, which does not cover 2016 (auto would have taken igrf14).
  magcal::test::CliRun r =
      run_cli("heading " + old_log.string() + " --params " + params.string() + " -o " + trace.string() + " -q");
  CHECK(r.code == 4);
  CHECK(r.err.find("outside the validity of model wmm2025 (2025.0 to 2030.0) (model igrf14 covers it") !=
        std::string::npos);
  r = run_cli("monitor " + old_log.string() + " --params " + params.string() + " -o " + (d / "ev.jsonl").string() +
              " -q");
  CHECK(r.code == 4);
  CHECK(r.err.find("outside the validity of model wmm2025") != std::string::npos);
  // --model overrides the recorded model.
  r = run_cli("heading " + old_log.string() + " --params " + params.string() + " -o " + trace.string() +
              " -q --model igrf14");
  CHECK(r.code == 0);
  // A recorded model that cannot be loaded: named, with the way out.
  auto doc = nlohmann::json::parse(slurp(params));
  doc["reference_field"]["model"] = "nosuch";
  const fs::path moved = d / "moved.json";
  std::ofstream(moved) << doc.dump(2) << "\n";
  r = run_cli("heading " + walk.string() + " --params " + moved.string() + " -o " + trace.string() + " -q");
  CHECK(r.code == 4);
  CHECK(r.err.find("magcal: error: " + moved.string() + ": the calibration was made with model 'nosuch' "
                   "(reference_field.model), which cannot be loaded: ") == 0);
  CHECK(r.err.find("; give --model NAME|PATH\n") != std::string::npos);
  // "passed": false (what calibrate --force writes for a rejected fit): refused, an input error.
  doc = nlohmann::json::parse(slurp(params));
  doc["passed"] = false;
  doc["checks"][0]["passed"] = false;
  const std::string failed_check = doc["checks"][0]["name"];
  const fs::path failed = d / "failed.json";
  std::ofstream(failed) << doc.dump(2) << "\n";
  const std::string refusal = "magcal: error: " + failed.string() +
                              ": this calibration failed its quality checks (\"passed\": false; failed: " +
                              failed_check + "), so its headings cannot be trusted; recalibrate, or use --force "
                              "to apply it anyway\n";
  fs::remove(trace);
  r = run_cli("heading " + walk.string() + " --params " + failed.string() + " -o " + trace.string() + " -q");
  CHECK(r.code == 3);  // exit_input
  CHECK(r.err == refusal);
  CHECK_FALSE(fs::exists(trace));
  r = run_cli("monitor " + walk.string() + " --params " + failed.string() + " -o " + (d / "ev.jsonl").string() +
              " -q");
  CHECK(r.code == 3);
  CHECK(r.err == refusal);
  CHECK(run_cli("heading " + walk.string() + " --params " + failed.string() + " -o " + trace.string() +
                " -q --force")
            .code == 0);
  CHECK(run_cli("monitor " + walk.string() + " --params " + failed.string() + " -o " + (d / "ev.jsonl").string() +
                " -q --force")
            .code == 0);
}

#endif  // MAGCAL_CLI
