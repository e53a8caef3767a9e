// Runs the built `magcal heading` on simulated logs.
#include "cmd_heading.hpp"
#include "cli_support.hpp"

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>

namespace fs = std::filesystem;

#ifdef MAGCAL_CLI

using magcal::test::calgary_site;
using magcal::test::fresh_dir;
using magcal::test::run_cli;
using magcal::test::slurp;

namespace {


}  // namespace

TEST_CASE("magcal heading: trace columns, calibrated error much smaller than raw on a validation walk",
          "[cli][heading]") {
  const fs::path d = fresh_dir("cli_heading_validation");
  // Same sensor (seed) for the calibration walk and the validation walk.
  REQUIRE(run_cli("simulate " + calgary_site + "--scenario dangling --seed 11 --duration-s 60 --heading-turn-deg 120 -o " +
                      (d / "cal.csv").string(),
                  d / "out", d / "err") == 0);
  REQUIRE(run_cli("simulate " + calgary_site + "--scenario validation --seed 11 -o " + (d / "val.csv").string(), d / "out",
                  d / "err") == 0);
  REQUIRE(run_cli("calibrate " + (d / "cal.csv").string() + " -o " + (d / "params.json").string(), d / "out",
                  d / "err") == 0);
  REQUIRE(run_cli("heading " + (d / "val.csv").string() + " --params " + (d / "params.json").string() + " -o " +
                      (d / "trace.csv").string() + " --summary " + (d / "summary.json").string(),
                  d / "out", d / "err") == 0);
  std::ifstream f(d / "trace.csv");
  std::string header;
  std::getline(f, header);
  CHECK(header == magcal::cli::heading_trace_header());
  CHECK(header.rfind("time_s,heading_ref_deg,heading_raw_deg,heading_mag_deg,error_deg", 0) == 0);
  // Recompute the statistics from the trace and compare with the summary.
  std::string line;
  double sum_abs = 0, max_abs = 0, sum_z2 = 0;
  long n = 0;
  while (std::getline(f, line)) {
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) c.push_back(cell);
    REQUIRE(c.size() == 12);
    const double ref = std::stod(c[1]), mag = std::stod(c[3]), err = std::stod(c[4]);
    double diff = mag - ref;
    while (diff > 180) diff -= 360;
    while (diff <= -180) diff += 360;
    CHECK(diff == Approx(err).margin(2e-3));
    sum_abs += std::abs(err);
    max_abs = std::max(max_abs, std::abs(err));
    // The tilt is that of the pitch and roll; the validation walk (±5°) is inside the envelope.
    const double pitch = std::stod(c[6]) * M_PI / 180, roll = std::stod(c[7]) * M_PI / 180;
    CHECK(std::stod(c[9]) == Approx(std::acos(std::cos(pitch) * std::cos(roll)) * 180 / M_PI).margin(2e-3));
    const double sigma = std::stod(c[10]);
    CHECK(sigma > 0.5);
    CHECK(c[11] == "1");
    sum_z2 += (err / sigma) * (err / sigma);
    ++n;
  }
  const auto s = nlohmann::json::parse(slurp(d / "summary.json"));
  // The expected σ per row: its normalized error, from the trace and in the summary, near 1 on a
  // simulated walk like the calibration's (the same noise).
  const double z_rms = s["expected_sigma"]["normalized_error_rms"].get<double>();
  CHECK(z_rms == Approx(std::sqrt(sum_z2 / double(n))).epsilon(2e-3));
  CHECK(z_rms > 0.7);
  CHECK(z_rms < 1.3);
  CHECK(s["rows_beyond_trusted_tilt"] == 0);
  CHECK(s["calibrated"]["samples"] == n);
  CHECK(s["calibrated"]["mean_abs_deg"].get<double>() == Approx(sum_abs / double(n)).margin(1e-3));
  CHECK(s["calibrated"]["max_abs_deg"].get<double>() == Approx(max_abs).margin(1e-3));
  const double cal_rms = s["calibrated"]["rms_deg"].get<double>();
  const double raw_rms = s["raw"]["rms_deg"].get<double>();
  CHECK(cal_rms < 3.0);
  CHECK(cal_rms * 5 < raw_rms);
  CHECK(s["calibrated"]["p95_abs_deg"].get<double>() <= s["calibrated"]["max_abs_deg"].get<double>());
  CHECK(slurp(d / "out").find("calibrated") != std::string::npos);
}

TEST_CASE("magcal heading: --max-abs-pitch flags rows and leaves them out", "[cli][heading]") {
  const fs::path d = fresh_dir("cli_heading_pitch");
  REQUIRE(run_cli("simulate " + calgary_site + "--scenario dangling --seed 12 --duration-s 10 -o " + (d / "log.csv").string(),
                  d / "out", d / "err") == 0);
  { std::ofstream(d / "p.json") << R"({"format_version":1,"fit":"bias","unit":"uT","passed":true,"bias":[0,0,0],"soft_iron":[[1,0,0],[0,1,0],[0,0,1]]})"; }
  REQUIRE(run_cli("heading " + (d / "log.csv").string() + " --params " + (d / "p.json").string() + " -o " +
                      (d / "t.csv").string() + " --max-abs-pitch 3 --summary " + (d / "s.json").string(),
                  d / "out", d / "err") == 0);
  const auto s = nlohmann::json::parse(slurp(d / "s.json"));
  CHECK(s["rows_excluded_pitch"].get<long>() > 0);
  CHECK(s["calibrated"]["samples"].get<long>() + s["rows_excluded_pitch"].get<long>() == s["rows"].get<long>());
  // Rows left out: in_stats 0. A hand-made params file without an envelope leaves the σ and
  // envelope cells empty.
  const std::string t = slurp(d / "t.csv");
  CHECK(std::regex_search(t, std::regex(",0,[0-9.]+,,\n")));
  CHECK_FALSE(s.contains("expected_sigma"));
}

TEST_CASE("magcal heading: a malformed params file is a located input error", "[cli][heading]") {
  const fs::path d = fresh_dir("cli_heading_bad_params");
  REQUIRE(run_cli("simulate " + calgary_site + "--scenario dangling --seed 13 --duration-s 2 -o " + (d / "log.csv").string(),
                  d / "out", d / "err") == 0);
  { std::ofstream(d / "bad.json") << "{\n  \"fit\": \"affine\",\n  \"bias_uT\": [1, 2,\n}\n"; }
  CHECK(run_cli("heading " + (d / "log.csv").string() + " --params " + (d / "bad.json").string() + " -o " +
                    (d / "t.csv").string(),
                d / "out", d / "err") == 3);
  CHECK(slurp(d / "err").rfind("magcal: error: " + (d / "bad.json").string() + ":4:1: ", 0) == 0);
  CHECK(!fs::exists(d / "t.csv"));
  { std::ofstream(d / "bad2.json") << R"({"format_version":1,"fit":"affine","unit":"uT","passed":true,"bias":[0,0,0]})"; }
  CHECK(run_cli("heading " + (d / "log.csv").string() + " --params " + (d / "bad2.json").string() + " -o " +
                    (d / "t.csv").string(),
                d / "out", d / "err") == 3);
  CHECK(slurp(d / "err").find("soft_iron") != std::string::npos);
}

#endif

TEST_CASE("HeadingErrorStats: mean, RMS, p95, max", "[cli][heading]") {
  magcal::cli::HeadingErrorStats s;
  CHECK(s.rms_deg() == 0.0);
  for (int i = 1; i <= 100; ++i) s.add(i % 2 ? -0.1 * i : 0.1 * i);
  s.add(std::nan(""));
  CHECK(s.count() == 100);
  CHECK(s.mean_abs_deg() == Approx(5.05));
  CHECK(s.max_abs_deg() == Approx(10.0));
  CHECK(s.p95_deg() == Approx(9.5).margin(0.021));
  CHECK(s.rms_deg() == Approx(std::sqrt(338.35 / 10.0)).epsilon(1e-6));
}
