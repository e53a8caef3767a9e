// --reference-heading-sigma on `magcal calibrate` and `magcal monitor`: a log whose
// reference heading is 4° noisy (1σ) fails the heading checks meant for a 1°
// reference, and passes once the accuracy is stated (quality.hpp widens the two
// heading limits by the excess reference error). The same for the online
// calibrator's candidates in `magcal monitor`.
#include "cli_support.hpp"

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

#ifdef MAGCAL_CLI

namespace fs = std::filesystem;
using magcal::test::run_cli;

TEST_CASE("magcal calibrate --reference-heading-sigma: a 4 deg reference passes once stated",
          "[cli][reference_sigma]") {
  const fs::path d = magcal::test::fresh_dir("cli_reference_sigma");
  const fs::path log = d / "walk.csv", params = d / "params.json";
  REQUIRE(run_cli("simulate --scenario dangling --heading-noise-deg 4 --seed 3 -o " + log.string()).code == 0);

  magcal::test::CliRun r = run_cli("calibrate " + log.string() + " -o " + params.string() + " -q");
  INFO(r.err);
  CHECK(r.code == 5);  // rejected
  CHECK(r.err.find("calibrated heading p95 error") != std::string::npos);
  CHECK(r.err.find("state a noisier reference with --reference-heading-sigma") != std::string::npos);
  CHECK_FALSE(fs::exists(params));

  r = run_cli("calibrate " + log.string() + " -o " + params.string() + " -q --reference-heading-sigma 4");
  INFO(r.err);
  CHECK(r.code == 0);
  REQUIRE(fs::exists(params));
  const std::string text = magcal::test::slurp(params);
  CHECK(text.find("error budget: per-sample sigma") != std::string::npos);
  CHECK(text.find("reference 4.00°") != std::string::npos);
  CHECK_FALSE(magcal::test::has_nan(text));

  r = run_cli("calibrate " + log.string() + " -o " + params.string() + " --reference-heading-sigma -1");
  CHECK(r.code == 2);  // usage: outside [0, 90]
}

TEST_CASE("magcal monitor --reference-heading-sigma: candidates rejected at 1 deg are accepted once stated",
          "[cli][reference_sigma]") {
  const fs::path d = magcal::test::fresh_dir("cli_reference_sigma_monitor");
  const fs::path log = d / "walk.csv", events = d / "events.jsonl";
  REQUIRE(run_cli("simulate --scenario dangling --heading-noise-deg 4 --seed 3 -o " + log.string()).code == 0);
  const auto count = [](const std::string& text, const std::string& what) {
    int n = 0;
    for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
    return n;
  };
  magcal::test::CliRun r = run_cli("monitor " + log.string() + " -o " + events.string() + " -q");
  INFO(r.err);
  REQUIRE(r.code == 0);
  std::string text = magcal::test::slurp(events);
  CHECK(count(text, "\"event\":\"calibrated\"") == 0);
  CHECK(count(text, "\"event\":\"rejected\"") >= 3);
  r = run_cli("monitor " + log.string() + " -o " + events.string() + " -q --reference-heading-sigma 4");
  REQUIRE(r.code == 0);
  text = magcal::test::slurp(events);
  CHECK(count(text, "\"event\":\"calibrated\"") == 1);
  r = run_cli("monitor " + log.string() + " -o " + events.string() + " -q --reference-heading-sigma 0");
  CHECK(r.code == 2);
}

TEST_CASE("magcal calibrate --reference-tilt-sigma: auto estimates the simulated tilt noise, a number is stated",
          "[cli][reference_sigma]") {
  const fs::path d = magcal::test::fresh_dir("cli_reference_tilt");
  const fs::path log = d / "pocket.csv", params = d / "params.json";
  // The pocket walk with the simulator's 0.5° of reference tilt noise (docs/design/priors.md).
  REQUIRE(run_cli("simulate --scenario pocket --heading-turn-deg 70 --swing-deg 40 --seed 1 -o " + log.string()).code ==
          0);
  const auto tilt_line = [](const magcal::test::CliRun& r) {
    const std::string all = r.out + r.err;
    const std::size_t p = all.find("reference tilt noise: ");
    return p == std::string::npos ? std::string() : all.substr(p, all.find('\n', p) - p);
  };
  magcal::test::CliRun r = run_cli("calibrate " + log.string() + " -o " + params.string() + " --force");
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  std::string line = tilt_line(r);
  CHECK(line.find("estimated from the residuals") != std::string::npos);
  CHECK(line.find("corrected for") != std::string::npos);
  const double est = std::stod(line.substr(std::string("reference tilt noise: ").size()));
  CHECK(est > 0.4);
  CHECK(est < 0.6);
  // The params file records the σ the fit corrected for, and where it came from.
  const auto noise = [&params] { return nlohmann::json::parse(magcal::test::slurp(params)).at("reference_noise"); };
  nlohmann::json n = noise();
  CHECK(n.at("tilt_source") == "estimated");
  CHECK(n.at("tilt_sigma_deg").get<double>() == Approx(est).margin(0.005));
  CHECK(n.at("tilt_estimate_significant") == true);
  CHECK(n.at("heading_sigma_deg").get<double>() > 0);

  r = run_cli("calibrate " + log.string() + " -o " + params.string() + " --force --reference-tilt-sigma 0");
  REQUIRE(r.code == 0);
  CHECK(tilt_line(r).empty());  // stated 0: no correction, nothing estimated
  n = noise();
  CHECK(n.at("tilt_source") == "none");
  CHECK(n.at("tilt_sigma_deg").get<double>() == 0);
  CHECK(n.at("tilt_estimate_deg").get<double>() == 0);
  r = run_cli("calibrate " + log.string() + " -o " + params.string() + " --force --reference-tilt-sigma 0.5");
  REQUIRE(r.code == 0);
  CHECK(tilt_line(r).find("0.50° (1σ, stated)") != std::string::npos);
  n = noise();
  CHECK(n.at("tilt_source") == "stated");
  CHECK(n.at("tilt_sigma_deg").get<double>() == 0.5);

  const fs::path fresh = d / "never.json";
  r = run_cli("calibrate " + log.string() + " -o " + fresh.string() + " --reference-tilt-sigma abc");
  CHECK(r.code == 2);
  CHECK(r.err.find("expected auto or degrees in [0, 90], got 'abc'") != std::string::npos);
  CHECK_FALSE(fs::exists(fresh));
}

#endif  // MAGCAL_CLI
