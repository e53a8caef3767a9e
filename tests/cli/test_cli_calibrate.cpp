// Runs the built `magcal calibrate` on simulated logs.
#include "cmd_calibrate.hpp"
#include "cli_support.hpp"

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#ifdef MAGCAL_CLI

namespace fs = std::filesystem;

using magcal::test::calgary_site;
using magcal::test::fresh_dir;
using magcal::test::has_nan;
using magcal::test::run_cli;
using magcal::test::slurp;

namespace {


/// Simulates a log into d/NAME.csv (+ truth) with extra simulate flags.
void simulate(const fs::path& d, const std::string& name, const std::string& flags) {
  REQUIRE(run_cli("simulate " + calgary_site + flags + " -o " + (d / (name + ".csv")).string() + " --truth " +
                      (d / (name + ".truth.json")).string(),
                  d / "sim.out", d / "sim.err") == 0);
}

}  // namespace

TEST_CASE("magcal calibrate: recovers the simulated sensor and passes", "[cli][calibrate]") {
  const fs::path d = fresh_dir("cli_calibrate_recover");
  simulate(d, "walk", "--scenario dangling --seed 3 --duration-s 60 --heading-turn-deg 120");
  const fs::path params = d / "params.json";
  // The simulated field is the model's, so --no-local-field: with the local field
  // estimated, a uniform gain goes to the field's intensity (the mean gain is held).
  REQUIRE(run_cli("calibrate " + (d / "walk.csv").string() + " -o " + params.string() +
                      " --fit affine --no-local-field --report " + (d / "report.json").string(),
                  d / "out", d / "err") == 0);
  const auto p = nlohmann::json::parse(slurp(params));
  const auto t = nlohmann::json::parse(slurp(d / "walk.truth.json"));
  CHECK(p["passed"] == true);
  CHECK(p["fit"] == "affine");
  for (int i = 0; i < 3; ++i) {
    CHECK(p["bias"][i].get<double>() == Approx(t["calibration"]["bias_uT"][i].get<double>()).margin(1.5));
    for (int j = 0; j < 3; ++j)
      CHECK(p["soft_iron"][i][j].get<double>() ==
            Approx(t["calibration"]["soft_iron"][i][j].get<double>()).margin(0.03));
  }
  CHECK(slurp(d / "out").find("result: passed") != std::string::npos);
  CHECK(nlohmann::json::parse(slurp(d / "report.json"))["params_written"] == true);
}

TEST_CASE("magcal calibrate: a span below the paper's rule, accepted by the heading sigma, says so",
          "[cli][calibrate]") {
  const fs::path d = fresh_dir("cli_calibrate_rescued_span");
  simulate(d, "texting", "--scenario dangling --seed 2 --swing-deg 10");  // pitch and roll spans ≈ 12°
  REQUIRE(run_cli("calibrate " + (d / "texting.csv").string() + " -o " + (d / "p.json").string(), d / "out",
                  d / "err") == 0);
  const std::string out = slurp(d / "out");
  INFO(out);
  // The check line reads "ok" below its minimum: the next line gives the reason.
  const std::regex ok_below(R"(ok +pitch_span +1[0-9]\.[0-9]+ deg +\(min 20\)\n +pitch span 1[0-9]° < 20° \(the paper's rule\), )"
                            R"(accepted: the predicted heading uncertainty is [0-9.]+° ≤ [0-9.]+° at tilts up to 20°)");
  CHECK(std::regex_search(out, ok_below));
  CHECK(out.find("result: passed") != std::string::npos);
}

TEST_CASE("magcal calibrate: every --fit kind runs and writes finite params", "[cli][calibrate]") {
  const fs::path d = fresh_dir("cli_calibrate_kinds");
  simulate(d, "walk", "--scenario dangling --seed 4 --duration-s 40 --heading-turn-deg 120");
  for (const char* k : {"auto", "diagonal", "affine", "bias", "sphere", "ellipsoid"}) {
    INFO(k);
    const fs::path params = d / (std::string(k) + ".json");
    const int rc = run_cli("calibrate " + (d / "walk.csv").string() + " -o " + params.string() + " --force --fit " + k,
                           d / "out", d / "err");
    CHECK((rc == 0 || rc == 5));
    REQUIRE(fs::exists(params));
    const std::string text = slurp(params);
    CHECK(!has_nan(text));
    const auto p = nlohmann::json::parse(text);
    // A model that could not be fitted leaves the identity calibration (fit "bias") and a failed "fit" check.
    bool fit_failed = false;
    for (const auto& c : p["checks"]) fit_failed = fit_failed || (c["name"] == "fit" && c["passed"] == false);
    if (std::string(k) != "auto" && !fit_failed) CHECK(p["fit"] == k);
    CHECK(p["passed"] == (rc == 0));
  }
}

TEST_CASE("magcal calibrate: insufficient coverage is rejected, file untouched, --force writes passed:false",
          "[cli][calibrate]") {
  const fs::path d = fresh_dir("cli_calibrate_coverage");
  simulate(d, "walk", "--scenario dangling --seed 5 --duration-s 30 --heading-turn-deg 30 --heading-wobble-deg 2");
  const fs::path params = d / "params.json";
  { std::ofstream(params) << "old\n"; }
  REQUIRE(run_cli("calibrate " + (d / "walk.csv").string() + " -o " + params.string(), d / "out", d / "err") == 5);
  const std::string err = slurp(d / "err");
  CHECK(err.find("magcal: error: calibration rejected (") != std::string::npos);
  CHECK(err.find("\n  - heading span ") != std::string::npos);
  CHECK(err.find(" < 70° required; turn further or lower --min-heading-span") != std::string::npos);
  CHECK(slurp(params) == "old\n");
  REQUIRE(run_cli("calibrate " + (d / "walk.csv").string() + " -o " + params.string() + " --force", d / "out",
                  d / "err") == 5);
  const auto p = nlohmann::json::parse(slurp(params));
  CHECK(p["passed"] == false);
  bool found = false;
  for (const auto& c : p["checks"])
    if (c["name"] == "heading_span") {
      found = true;
      CHECK(c["passed"] == false);
      CHECK(c["code"] == "heading_span_too_small");
    }
  CHECK(found);
  // Lowering the threshold is the documented remedy (the quality checks may still fail).
  const int rc = run_cli("calibrate " + (d / "walk.csv").string() + " -o " + (d / "p2.json").string() +
                             " --min-heading-span 10 --force",
                         d / "out", d / "err");
  CHECK((rc == 0 || rc == 5));
  CHECK(slurp(d / "err").find("--min-heading-span") == std::string::npos);
}

TEST_CASE("magcal calibrate: a log in nT read as uT suggests --mag-unit nT", "[cli][calibrate]") {
  const fs::path d = fresh_dir("cli_calibrate_unit");
  simulate(d, "walk", "--scenario dangling --seed 6 --duration-s 10");
  // Rewrite the mag columns ×1000 (nT).
  std::ifstream in(d / "walk.csv");
  std::ofstream out(d / "walk_nT.csv");
  std::string line;
  std::getline(in, line);
  out << line << "\n";
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell;
    int col = 0;
    std::string row;
    while (std::getline(ss, cell, ',')) {
      if (col >= 1 && col <= 3) cell = std::to_string(std::stod(cell) * 1000.0);
      row += (col ? "," : "") + cell;
      ++col;
    }
    out << row << "\n";
  }
  out.close();
  const fs::path params = d / "params.json";
  CHECK(run_cli("calibrate " + (d / "walk_nT.csv").string() + " -o " + params.string(), d / "out", d / "err") == 3);
  CHECK(slurp(d / "err").find("use --mag-unit nT") != std::string::npos);
  CHECK(!fs::exists(params));
  CHECK(run_cli("calibrate " + (d / "walk_nT.csv").string() + " --mag-unit nT --force -o " + params.string(),
                d / "out", d / "err") != 3);
}

TEST_CASE("magcal calibrate: degenerate logs give no NaN", "[cli][calibrate]") {
  const fs::path d = fresh_dir("cli_calibrate_degenerate");
  const std::string header = "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,decimal_year\n";
  {
    std::ofstream f(d / "same.csv");  // identical samples
    f << header;
    for (int i = 0; i < 50; ++i) f << i * 0.02 << ",10,-20,40,30,0,0,51.08,-114.13,1100,2026.4\n";
  }
  {
    std::ofstream f(d / "still.csv");  // constant attitude, noisy readings
    f << header;
    for (int i = 0; i < 50; ++i) f << i * 0.02 << "," << 10 + 0.1 * (i % 3) << ",-20," << 40 - 0.1 * (i % 5) << ",30,0,0,51.08,-114.13,1100,2026.4\n";
  }
  for (const char* name : {"same", "still"}) {
    for (const char* k : {"auto", "affine", "diagonal", "bias", "sphere", "ellipsoid"}) {
      INFO(name << " " << k);
      const fs::path params = d / (std::string(name) + k + ".json");
      CHECK(run_cli("calibrate " + (d / (std::string(name) + ".csv")).string() + " --fit " + k + " --force -o " +
                        params.string() + " --report " + (d / "r.json").string(),
                    d / "out", d / "err") == 5);
      REQUIRE(fs::exists(params));
      CHECK(!has_nan(slurp(params)));
      CHECK(!has_nan(slurp(d / "r.json")));
      CHECK(!has_nan(slurp(d / "out")));
      CHECK(nlohmann::json::parse(slurp(params))["passed"] == false);
    }
  }
}

#endif

TEST_CASE("LogMedian: median within its bin resolution", "[cli][calibrate]") {
  magcal::cli::LogMedian m;
  CHECK(m.median() == 0.0);
  for (int i = 1; i <= 999; ++i) m.add(double(i));
  m.add(-1.0);
  CHECK(m.count() == 999);
  CHECK(m.median() == Approx(500.0).epsilon(0.0013));
}
