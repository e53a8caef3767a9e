// magcal calibrate / heading on several logs: the naming rule, --jobs, failures
// that stay with their input, the exit code of the worst, and (batch.hpp) the
// helpers called directly.
#include "batch.hpp"
#include "cli_support.hpp"
#include "errors.hpp"

#include <catch2/catch.hpp>

#include <sstream>
#include <stdexcept>

#ifdef MAGCAL_CLI

namespace fs = std::filesystem;
using magcal::test::calgary_site;
using magcal::test::fresh_dir;
using magcal::test::run_cli;
using magcal::test::slurp;

namespace {


void simulate(const fs::path& file, const std::string& flags) {
  const magcal::test::CliRun r = run_cli("simulate " + calgary_site + flags + " -o '" + file.string() + "'");
  INFO(r.err);
  REQUIRE(r.code == 0);
}

/// Three good logs (different seeds) in d/logs.
fs::path three_logs(const fs::path& d) {
  const fs::path logs = d / "logs";
  fs::create_directories(logs);
  for (int seed = 1; seed <= 3; ++seed)
    simulate(logs / ("walk" + std::to_string(seed) + ".csv"),
             "--scenario dangling --duration-s 40 --heading-turn-deg 120 --seed " + std::to_string(seed));
  return logs;
}

}  // namespace

TEST_CASE("batch: a directory of logs gives one params file per log, named by the rule", "[cli][batch]") {
  const fs::path d = fresh_dir("cli_batch_dir");
  const fs::path logs = three_logs(d);
  const magcal::test::CliRun r = run_cli("calibrate '" + logs.string() + "' -o '" + (d / "out").string() +
                                         "' --fit diagonal --report '" + (d / "rep").string() + "'");
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  for (int seed = 1; seed <= 3; ++seed) {
    const std::string stem = "walk" + std::to_string(seed);
    CHECK(fs::is_regular_file(d / "out" / (stem + ".params.json")));
    CHECK(fs::is_regular_file(d / "rep" / (stem + ".report.json")));
    CHECK(r.out.find((logs / (stem + ".csv")).string()) != std::string::npos);
  }
  // The reports are printed in input (name) order.
  CHECK(r.out.find("walk1.csv") < r.out.find("walk2.csv"));
  CHECK(r.out.find("walk2.csv") < r.out.find("walk3.csv"));
  // A single-input run writes the same params as the batch did for that input.
  const fs::path single = d / "single.params.json";
  REQUIRE(run_cli("calibrate '" + (logs / "walk2.csv").string() + "' -o '" + single.string() + "' --fit diagonal")
              .code == 0);
  CHECK(slurp(single) == slurp(d / "out" / "walk2.params.json"));
}

TEST_CASE("batch: --jobs 2 gives byte-identical outputs to --jobs 1", "[cli][batch]") {
  const fs::path d = fresh_dir("cli_batch_jobs");
  const fs::path logs = three_logs(d);
  const magcal::test::CliRun r1 =
      run_cli("calibrate '" + logs.string() + "' -o '" + (d / "j1").string() + "' --jobs 1");
  const magcal::test::CliRun r2 =
      run_cli("calibrate '" + logs.string() + "' -o '" + (d / "j2").string() + "' --jobs 2");
  INFO(r1.err << r2.err);
  REQUIRE(r1.code == 0);
  REQUIRE(r2.code == 0);
  // The printed reports name their output file, which differs (j1 vs j2) only there.
  std::string out2 = r2.out;
  for (std::size_t p; (p = out2.find("/j2/")) != std::string::npos;) out2.replace(p, 4, "/j1/");
  CHECK(out2 == r1.out);
  for (int seed = 1; seed <= 3; ++seed) {
    const std::string f = "walk" + std::to_string(seed) + ".params.json";
    REQUIRE(fs::is_regular_file(d / "j1" / f));
    CHECK(slurp(d / "j1" / f) == slurp(d / "j2" / f));
  }
  // heading, too: traces and summaries.
  const std::string params = (d / "j1" / "walk1.params.json").string();
  const magcal::test::CliRun h1 = run_cli("heading '" + logs.string() + "' --params '" + params + "' -o '" +
                                          (d / "h1").string() + "' --summary '" + (d / "s1").string() + "' -j 1");
  const magcal::test::CliRun h2 = run_cli("heading '" + logs.string() + "' --params '" + params + "' -o '" +
                                          (d / "h2").string() + "' --summary '" + (d / "s2").string() + "' -j 2");
  INFO(h1.err << h2.err);
  REQUIRE(h1.code == 0);
  REQUIRE(h2.code == 0);
  for (int seed = 1; seed <= 3; ++seed) {
    const std::string stem = "walk" + std::to_string(seed);
    REQUIRE(fs::is_regular_file(d / "h1" / (stem + ".heading.csv")));
    CHECK(slurp(d / "h1" / (stem + ".heading.csv")) == slurp(d / "h2" / (stem + ".heading.csv")));
    CHECK(slurp(d / "s1" / (stem + ".summary.json")) == slurp(d / "s2" / (stem + ".summary.json")));
  }
}

TEST_CASE("batch: a bad log is reported with its file name and does not stop the others", "[cli][batch]") {
  const fs::path d = fresh_dir("cli_batch_fail");
  const fs::path logs = three_logs(d);
  // walk0 (first) is broken at line 3; walk9 (last) is too short to calibrate (rejected).
  {
    std::ofstream bad(logs / "walk0.csv");
    bad << "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,decimal_year\n"
           "0,20,1,40,10,1,2,51,-114,1100,2026.4\n"
           "0.01,20,abc,40,10,1,2,51,-114,1100,2026.4\n";
  }
  simulate(logs / "walk9.csv", "--scenario dangling --duration-s 2 --seed 9");
  const magcal::test::CliRun r =
      run_cli("calibrate '" + logs.string() + "' -o '" + (d / "out").string() + "' --jobs 2");
  INFO(r.out << r.err);
  // Worst of: input error (3) and rejected (5) → input error.
  CHECK(r.code == magcal::cli::exit_input);
  CHECK(r.err.find((logs / "walk0.csv").string() + ":3:") != std::string::npos);
  CHECK(r.err.find((logs / "walk9.csv").string() + ": calibration rejected") != std::string::npos);
  CHECK(r.err.find("2 of 5 logs failed") != std::string::npos);
  CHECK_FALSE(fs::exists(d / "out" / "walk0.params.json"));
  CHECK_FALSE(fs::exists(d / "out" / "walk9.params.json"));
  for (int seed = 1; seed <= 3; ++seed)
    CHECK(fs::is_regular_file(d / "out" / ("walk" + std::to_string(seed) + ".params.json")));
  // No temporary files left behind.
  for (const fs::directory_entry& e : fs::directory_iterator(d / "out"))
    CHECK(e.path().string().find(".params.json") + 12 == e.path().string().size());

  // Only rejections: exit code 5.
  fs::remove(logs / "walk0.csv");
  const magcal::test::CliRun r2 = run_cli("calibrate '" + logs.string() + "' -o '" + (d / "out2").string() + "'");
  CHECK(r2.code == magcal::cli::exit_rejected);
}

TEST_CASE("batch: ambiguous command lines are usage errors before anything runs", "[cli][batch]") {
  const fs::path d = fresh_dir("cli_batch_ambiguous");
  const fs::path logs = three_logs(d);
  const fs::path other = d / "other";
  fs::create_directories(other);
  fs::copy_file(logs / "walk1.csv", other / "walk1.csv");
  SECTION("two inputs with the same stem") {
    const magcal::test::CliRun r = run_cli("calibrate '" + (logs / "walk1.csv").string() + "' '" +
                                           (other / "walk1.csv").string() + "' -o '" + (d / "out").string() + "'");
    CHECK(r.code == magcal::cli::exit_usage);
    CHECK(r.err.find("same name 'walk1'") != std::string::npos);
    CHECK_FALSE(fs::exists(d / "out"));
  }
  SECTION("-o is an existing file") {
    std::ofstream(d / "file.json") << "{}";
    const magcal::test::CliRun r = run_cli("calibrate '" + logs.string() + "' -o '" + (d / "file.json").string() + "'");
    CHECK(r.code == magcal::cli::exit_usage);
    CHECK(r.err.find("is a file") != std::string::npos);
    CHECK(slurp(d / "file.json") == "{}");
  }
  SECTION("heading -o - with several logs") {
    const magcal::test::CliRun r =
        run_cli("heading '" + logs.string() + "' --params '" + (d / "none.json").string() + "' -o -");
    CHECK(r.code == magcal::cli::exit_usage);
    CHECK(r.err.find("output directory") != std::string::npos);
  }
  SECTION("an empty directory") {
    fs::create_directories(d / "empty");
    const magcal::test::CliRun r = run_cli("calibrate '" + (d / "empty").string() + "' -o '" + (d / "out").string() + "'");
    CHECK(r.code == magcal::cli::exit_usage);
    CHECK(r.err.find("no .csv files") != std::string::npos);
  }
}

#endif  // MAGCAL_CLI

TEST_CASE("batch: run_batch keeps item order and reports the worst exit code", "[cli][batch]") {
  using namespace magcal::cli;
  CHECK(worse_exit_code(exit_rejected, exit_input) == exit_input);
  CHECK(worse_exit_code(exit_input, exit_rejected) == exit_input);
  CHECK(worse_exit_code(exit_ok, exit_rejected) == exit_rejected);
  CHECK(worse_exit_code(exit_io, exit_model) == exit_io);
  CHECK(worse_exit_code(exit_internal, exit_usage) == exit_internal);
  for (int jobs : {1, 2, 4}) {
    std::ostringstream report, errors;
    const BatchOutcome b = run_batch(
        6, jobs,
        [](std::size_t i, std::ostream& out) {
          out << "item " << i << "\n";
          if (i == 1) throw CliError(exit_rejected, "rejected");
          if (i == 4) throw InputError("f4.csv", 7, 2, "bad field");
        },
        [](std::size_t i) { return "f" + std::to_string(i) + ".csv"; }, report, errors);
    INFO("jobs " << jobs);
    CHECK(report.str() == "item 0\nitem 1\nitem 2\nitem 3\nitem 4\nitem 5\n");
    CHECK(errors.str() == "magcal: error: f1.csv: rejected\nmagcal: error: f4.csv:7:2: bad field\n");
    CHECK(b.failed == 2);
    CHECK(b.worst_exit_code == exit_input);
  }
}
