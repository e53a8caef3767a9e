// The unit check of calibrate, heading and monitor (unit_check.hpp) on simulated
// logs rewritten in nT or mG: refused with the flag to use, unless --mag-unit was
// given explicitly (then a warning); simulated walks at weak, mid and strong field
// sites in µT give no unit message.
#include "cli_support.hpp"

#include <fstream>
#include <sstream>
#include <string>

#ifdef MAGCAL_CLI

namespace fs = std::filesystem;

using magcal::test::fresh_dir;
using magcal::test::run_cli;
using magcal::test::slurp;

namespace {

/// Copies log `in` to `out` with the three mag columns (1..3) multiplied by `factor`.
void rescale_mag(const fs::path& in_path, const fs::path& out_path, double factor) {
  std::ifstream in(in_path);
  std::ofstream out(out_path);
  std::string line;
  std::getline(in, line);
  out << line << "\n";
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell, row;
    int col = 0;
    while (std::getline(ss, cell, ',')) {
      if (col >= 1 && col <= 3) cell = std::to_string(std::stod(cell) * factor);
      row += (col ? "," : "") + cell;
      ++col;
    }
    out << row << "\n";
  }
}

}  // namespace

TEST_CASE("magcal heading and monitor: a log in nT is refused with --mag-unit nT, unless a unit is given",
          "[cli][unit_check]") {
  const fs::path d = fresh_dir("cli_unit_check");
  const std::string where = "--lat 51.08 --lon -114.13 --alt 1100 --date 2026-06-01 ";
  REQUIRE(run_cli("simulate " + where + "--scenario dangling --seed 11 --duration-s 60 --heading-turn-deg 120 -o " +
                      (d / "walk.csv").string(),
                  d / "out", d / "err") == 0);
  REQUIRE(run_cli("calibrate " + (d / "walk.csv").string() + " -o " + (d / "params.json").string(), d / "out",
                  d / "err") == 0);
  CHECK(slurp(d / "err").find("--mag-unit") == std::string::npos);
  rescale_mag(d / "walk.csv", d / "walk_nT.csv", 1000.0);
  rescale_mag(d / "walk.csv", d / "walk_mG.csv", 10.0);
  const std::string nT = (d / "walk_nT.csv").string(), params = " --params " + (d / "params.json").string();

  // heading: refused, no trace written.
  CHECK(run_cli("heading " + nT + params + " -o " + (d / "trace.csv").string(), d / "out", d / "err") == 3);
  CHECK(slurp(d / "err").find("the log looks like nT; use --mag-unit nT") != std::string::npos);
  CHECK(!fs::exists(d / "trace.csv"));
  CHECK(run_cli("heading " + nT + params + " --mag-unit nT -o " + (d / "trace.csv").string(), d / "out", d / "err") == 0);
  CHECK(slurp(d / "err").find("looks like") == std::string::npos);
  // Explicit --mag-unit uT on the nT log: never overruled, a warning.
  CHECK(run_cli("heading " + nT + params + " --mag-unit uT -o " + (d / "trace2.csv").string(), d / "out",
                d / "err") == 0);
  CHECK(slurp(d / "err").find("magcal: warning:") != std::string::npos);
  CHECK(slurp(d / "err").find("kept: --mag-unit was given explicitly") != std::string::npos);

  // monitor: refused, from an uncalibrated start and with --params.
  CHECK(run_cli("monitor " + nT + " -q -o " + (d / "events.jsonl").string(), d / "out", d / "err") == 3);
  CHECK(slurp(d / "err").find("use --mag-unit nT") != std::string::npos);
  CHECK(run_cli("monitor " + nT + params + " -q -o " + (d / "events.jsonl").string(), d / "out", d / "err") == 3);
  CHECK(run_cli("monitor " + nT + " --mag-unit nT -q -o " + (d / "events.jsonl").string(), d / "out", d / "err") == 0);

  // calibrate: mG named; explicit --mag-unit uT only warns (then the quality checks decide).
  const std::string mG = (d / "walk_mG.csv").string();
  CHECK(run_cli("calibrate " + mG + " -o " + (d / "p_mG.json").string(), d / "out", d / "err") == 3);
  CHECK(slurp(d / "err").find("use --mag-unit mG") != std::string::npos);
  CHECK(run_cli("calibrate " + mG + " --mag-unit uT -o " + (d / "p_mG.json").string(), d / "out", d / "err") != 3);
  CHECK(slurp(d / "err").find("kept: --mag-unit was given explicitly") != std::string::npos);
  CHECK(run_cli("calibrate " + mG + " --mag-unit mG -o " + (d / "p_mG.json").string(), d / "out", d / "err") == 0);
}

TEST_CASE("magcal calibrate: simulated walks at weak, mid and strong field sites give no unit message",
          "[cli][unit_check]") {
  const fs::path d = fresh_dir("cli_unit_check_sites");
  // South Atlantic anomaly (F ≈ 22 µT), Grenoble (47 µT), near the south magnetic pole (≈ 64 µT).
  for (const std::string place : {"--lat -26 --lon -50 --alt 0", "--lat 45.218 --lon 5.807 --alt 220",
                                  "--lat -66 --lon 139 --alt 0"}) {
    INFO(place);
    const std::string log = (d / "site.csv").string();
    REQUIRE(run_cli("simulate " + place + " --date 2026-06-01 --scenario dangling --seed 5 --duration-s 60 -o " + log,
                    d / "out", d / "err") == 0);
    run_cli("calibrate " + log + " -o " + (d / "p.json").string(), d / "out", d / "err");
    CHECK(slurp(d / "err").find("--mag-unit") == std::string::npos);
    CHECK(slurp(d / "err").find("mounted") == std::string::npos);
  }
}

TEST_CASE("magcal monitor: the real BROAD trials give no unit message (a slow first turn is no unit evidence)",
          "[cli][real]") {
  MAGCAL_REQUIRE_SHARED();
  const fs::path data = magcal::test::shared_dir() / "data/real/broad";
  const fs::path d = fresh_dir("cli-unit-broad");
  int checked = 0;
  for (const char* trial : {"broad_02_undisturbed_slow_rotation_B.csv", "broad_05_undisturbed_slow_rotation_with_breaks_B.csv",
                            "broad_07_undisturbed_fast_rotation_B.csv"}) {
    const fs::path log = data / trial, err = d / "err.txt";
    if (!fs::exists(log)) continue;
    REQUIRE(run_cli("monitor \"" + log.string() + "\" -q -o \"" + (d / "events.jsonl").string() + "\"", err) == 0);
    const std::string said = slurp(err);
    INFO(trial << ": " << said);
    CHECK(said.find("unit") == std::string::npos);
    ++checked;
  }
  if (checked == 0) WARN("SKIPPED: " << data.string() << " lacks the BROAD trials");
}

#endif  // MAGCAL_CLI
