// One consistent CLI (issue 15): every error line starts "magcal: error:",
// CLI11's parse errors included; the documented exit codes (a missing file is
// an input error, 3); an unknown option named as such; --version on every
// subcommand; a PX4 ulog2csv export gets one "use magcal import" error.
#include "cli_support.hpp"
#include "errors.hpp"
#include "export_hint.hpp"

#include <magcal/version.hpp>

#include <fstream>
#include <sstream>
#include <vector>

namespace fs = std::filesystem;

using magcal::test::cli_subcommands;
using magcal::test::fresh_dir;
using magcal::test::run_cli;
using magcal::test::source_dir;

namespace {

std::string sample() { return "'" + (source_dir() / "data" / "samples" / "dangling_walk.csv").string() + "'"; }

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> v;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

/// A two-topic PX4 ulog2csv export (the column layout of pyulog's files) in `dir`,
/// as LOG_sensor_mag_0.csv and LOG_vehicle_attitude_0.csv.
void write_ulog_export(const fs::path& dir, const std::string& log) {
  std::ofstream(dir / (log + "_sensor_mag_0.csv"))
      << "timestamp,timestamp_sample,device_id,x,y,z,temperature,error_count,is_external\n"
         "1000000,999000,1,0.1,0.2,0.4,30,0,1\n";
  std::ofstream(dir / (log + "_vehicle_attitude_0.csv"))
      << "timestamp,q[0],q[1],q[2],q[3],delta_q_reset[0],delta_q_reset[1],delta_q_reset[2],delta_q_reset[3],"
         "quat_reset_counter\n"
         "1000000,1,0,0,0,0,0,0,0,0\n";
}

}  // namespace

TEST_CASE("px4_export_hint: ulog2csv headers and file names", "[cli][errors]") {
  using magcal::cli::px4_export_hint;
  const std::vector<std::string> mag = {"timestamp", "timestamp_sample", "device_id", "x", "y", "z"};
  const std::string h = px4_export_hint("d/flight_sensor_mag_1.csv", mag);
  CHECK(h.find("PX4 ulog2csv export") != std::string::npos);
  CHECK(h.find("`magcal import --preset px4 --ulog-prefix d/flight --mag-topic sensor_mag_1 -o flight.csv`") !=
        std::string::npos);
  // vehicle_attitude: the default mag topic, no --mag-topic.
  CHECK(px4_export_hint("flight_vehicle_attitude_0.csv", {"timestamp", "q[0]", "q[1]", "q[2]", "q[3]"})
            .find("`magcal import --preset px4 --ulog-prefix flight -o flight.csv`") != std::string::npos);
  // A name that is not LOG_<topic>_<N>.csv: the generic form.
  CHECK(px4_export_hint("mag.csv", mag).find("--ulog-prefix DIR/LOG") != std::string::npos);
  // A path needing quotes is quoted for the shell.
  CHECK(px4_export_hint("my logs/f_sensor_mag_0.csv", mag).find("--ulog-prefix 'my logs/f'") != std::string::npos);
  // Not an export: magcal's own columns, or a header without the topic fields.
  CHECK(px4_export_hint("a.csv", {"time_s", "mag_x", "mag_y", "mag_z"}).empty());
  CHECK(px4_export_hint("a.csv", {"timestamp", "mx", "my", "mz"}).empty());
  CHECK(px4_export_hint("a.csv", {}).empty());
}

TEST_CASE("px4_directory_hint: a folder of ulog2csv files, and folders that are not", "[cli][errors]") {
  using magcal::cli::px4_directory_hint;
  const fs::path d = fresh_dir("cli_errors_dir_hint");
  CHECK(px4_directory_hint(d.string()).empty());
  std::ofstream(d / "walk_sensor_mag_0.csv") << "x\n";  // a mag topic without the attitude: not an export
  CHECK(px4_directory_hint(d.string()).empty());
  write_ulog_export(d, "a");
  write_ulog_export(d, "b");
  std::ofstream(d / "b_vehicle_magnetometer_0.csv") << "timestamp,magnetometer_ga[0]\n";
  const std::string h = px4_directory_hint(d.string());
  CHECK(h.find("--ulog-prefix " + (d / "a").string() + " --mag-topic sensor_mag_0 -o a.csv`") != std::string::npos);
  CHECK(h.find("--ulog-prefix " + (d / "b").string() + " -o b.csv`") != std::string::npos);  // vehicle_magnetometer
  CHECK(px4_directory_hint((d / "nowhere").string()).empty());
}

#ifdef MAGCAL_CLI

TEST_CASE("CLI11's parse errors: 'magcal: error:' and a --help hint, exit 2", "[cli][errors]") {
  struct Case {
    std::string args, message, hint;
  };
  const Case cases[] = {
      {"calibrate", "magcal: error: log is required", "run 'magcal calibrate --help' for its usage"},
      {"field --lat abc --lon 0 --date 2026.0", "magcal: error: ", "run 'magcal field --help' for its usage"},
      {"calibrate " + sample() + " -o x.json --jobs", "magcal: error: ", "run 'magcal calibrate --help' for its usage"},
      {"frobnicate", "magcal: error: unknown subcommand 'frobnicate'", "run 'magcal --help' for the subcommands"},
      {"", "magcal: error: ", "run 'magcal --help' for the subcommands"},
  };
  for (const Case& c : cases) {
    INFO(c.args);
    const magcal::test::CliRun r = run_cli(c.args);
    CHECK(r.code == magcal::cli::exit_usage);
    const std::vector<std::string> l = lines(r.err);
    REQUIRE(l.size() == 2);
    CHECK(l[0].rfind(c.message, 0) == 0);
    CHECK(l[1] == c.hint);
    CHECK(r.out.empty());
  }
}

TEST_CASE("a mistyped option is an unknown option, named, with the closest one", "[cli][errors]") {
  const fs::path d = fresh_dir("cli_errors_unknown");
  // CLI11 would take 'affine' as a second log and report "Path does not exist: affine".
  magcal::test::CliRun r = run_cli("calibrate " + sample() + " --fitt affine -o " + q(d / "p.json"));
  CHECK(r.code == magcal::cli::exit_usage);
  CHECK(r.err ==
        "magcal: error: unknown option '--fitt' (did you mean '--fit'?)\nrun 'magcal calibrate --help' for its usage\n");
  CHECK_FALSE(fs::exists(d / "p.json"));
  r = run_cli("calibrate " + sample() + " --fitt=affine -o " + q(d / "p.json"));
  CHECK(r.err.rfind("magcal: error: unknown option '--fitt' (did you mean '--fit'?)\n", 0) == 0);
  // Nothing close: no suggestion.
  r = run_cli("field --lat 0 --lon 0 --date 2026.0 --zzzzzzzz");
  CHECK(r.code == magcal::cli::exit_usage);
  CHECK(r.err.rfind("magcal: error: unknown option '--zzzzzzzz'\n", 0) == 0);
  // A stray argument of a one-log subcommand.
  r = run_cli("monitor " + sample() + " " + sample() + " -o " + q(d / "e.jsonl"));
  CHECK(r.code == magcal::cli::exit_usage);
  CHECK(r.err.rfind("magcal: error: unexpected argument '", 0) == 0);
}

TEST_CASE("a missing input file is an input error (exit 3) naming the file", "[cli][errors]") {
  const fs::path d = fresh_dir("cli_errors_missing");
  const std::string nosuch = (d / "nosuch.csv").string();
  REQUIRE(run_cli("calibrate " + sample() + " -o " + q(d / "p.json"), d / "err") == 0);
  const std::string expected = "magcal: error: " + nosuch + ": no such file or directory\n";
  const std::string cmds[] = {
      "calibrate " + nosuch + " -o " + q(d / "out.json"),
      "calibrate " + sample() + " " + nosuch + " -o " + q(d / "outdir"),  // a batch
      "heading " + nosuch + " --params " + q(d / "p.json") + " -o " + q(d / "out.csv"),
      "monitor " + sample() + " --params " + nosuch + " -o " + q(d / "out.jsonl"),
      "field --input " + nosuch,
      "convert-model " + nosuch + " -o " + q(d / "out.wmm"),
  };
  for (const std::string& c : cmds) {
    INFO(c);
    const magcal::test::CliRun r = run_cli(c);
    CHECK(r.code == magcal::cli::exit_input);
    CHECK(r.err == expected);
  }
  // The monitor log is opened by the reader ('-' is stdin): the same exit code.
  const magcal::test::CliRun r = run_cli("monitor " + nosuch + " -o " + q(d / "out.jsonl"));
  CHECK(r.code == magcal::cli::exit_input);
  CHECK(r.err.rfind("magcal: error: " + nosuch + ": ", 0) == 0);
  for (const char* out : {"out.json", "outdir", "out.csv", "out.jsonl", "out.wmm"}) CHECK_FALSE(fs::exists(d / out));
}

TEST_CASE("magcal: --version works on every subcommand, before any other check", "[cli][errors]") {
  const std::string version = std::string("magcal ") + MAGCAL_VERSION + "\n";
  for (const char* name : cli_subcommands) {
    INFO(name);
    const magcal::test::CliRun r = run_cli(std::string(name) + " --version");
    CHECK(r.code == 0);
    CHECK(r.out == version);
    CHECK(r.err.empty());
  }
  const magcal::test::CliRun r = run_cli("calibrate nosuch.csv --version");
  CHECK(r.code == 0);
  CHECK(r.out == version);
}

TEST_CASE("a PX4 ulog2csv export given as a log: one error naming magcal import", "[cli][errors]") {
  const fs::path d = fresh_dir("cli_errors_ulog");
  const fs::path exp = d / "export";
  fs::create_directories(exp);
  write_ulog_export(exp, "flight");
  REQUIRE(run_cli("calibrate " + sample() + " -o " + q(d / "p.json"), d / "err") == 0);
  const std::string dir_cmd =
      "`magcal import --preset px4 --ulog-prefix " + (exp / "flight").string() + " --mag-topic sensor_mag_0 -o flight.csv`";
  struct Case {
    std::string args, must_have;
  };
  const Case cases[] = {
      {"calibrate " + q(exp) + " -o " + q(d / "out"), dir_cmd},
      {"heading " + q(exp) + " --params " + q(d / "p.json") + " -o " + q(d / "out"), dir_cmd},
      {"monitor " + q(exp) + " -o " + q(d / "e.jsonl"), dir_cmd},
      {"calibrate " + q(exp / "flight_sensor_mag_0.csv") + " -o " + q(d / "p2.json"), dir_cmd},
      {"heading " + q(exp / "flight_vehicle_attitude_0.csv") + " --params " + q(d / "p.json") + " -o " +
           q(d / "t.csv"),
       "`magcal import --preset px4 --ulog-prefix " + (exp / "flight").string() + " -o flight.csv`"},
      {"monitor " + q(exp / "flight_sensor_mag_0.csv") + " -o " + q(d / "e.jsonl"), dir_cmd},
  };
  for (const Case& c : cases) {
    INFO(c.args);
    const magcal::test::CliRun r = run_cli(c.args);
    INFO(r.err);
    CHECK(r.code == magcal::cli::exit_input);
    const std::vector<std::string> l = lines(r.err);
    REQUIRE(l.size() == 1);  // one error, not one "missing column" per column
    CHECK(l[0].rfind("magcal: error: ", 0) == 0);
    CHECK(l[0].find("looks like a PX4 ulog2csv export") != std::string::npos);
    CHECK(l[0].find(c.must_have) != std::string::npos);
    CHECK(l[0].find("missing column") == std::string::npos);
  }
  CHECK_FALSE(fs::exists(d / "out"));
  CHECK_FALSE(fs::exists(d / "p2.json"));
  CHECK_FALSE(fs::exists(d / "e.jsonl"));
}

TEST_CASE("the magcal import command of the hint converts the real PX4 export", "[cli][errors][real]") {
  MAGCAL_REQUIRE_SHARED();
  const fs::path px4 = magcal::test::shared_dir() / "data" / "real" / "px4" / "sample_log_small";
  const fs::path d = fresh_dir("cli_errors_ulog_real");
  const magcal::test::CliRun r = run_cli("calibrate " + q(px4) + " -o " + q(d / "out"));
  CHECK(r.code == magcal::cli::exit_input);
  REQUIRE(lines(r.err).size() == 1);
  const std::size_t a = r.err.find("`magcal import "), b = r.err.find('`', a + 1);
  REQUIRE(a != std::string::npos);
  REQUIRE(b != std::string::npos);
  const std::string cmd = r.err.substr(a + 8, b - a - 8);  // "import --preset px4 ..."
  CHECK(cmd.find("--ulog-prefix " + (px4 / "sample_log_small").string()) != std::string::npos);
  // Run it as printed (in the scratch directory: -o is a bare file name).
  const std::string run = "cd " + q(d) + " && '" + MAGCAL_CLI + "' " + cmd + " -q";
  CHECK(std::system(run.c_str()) == 0);
  CHECK(fs::file_size(d / "sample_log_small.csv") > 0);
}

#endif  // MAGCAL_CLI
