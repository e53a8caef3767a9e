// Parsing on a second thread (LogSampleReader reader_thread, magcal calibrate /
// heading by default) gives exactly the single-threaded results: the same
// samples, the same counters, the same first error at the same row, and
// byte-identical CLI outputs.
#include "cli_support.hpp"
#include "errors.hpp"
#include "log_samples.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

namespace fs = std::filesystem;
using namespace magcal::cli;
using magcal::ReferenceField;

namespace {

/// A log of `rows` rows (several reader batches); row `bad_row` (1-based data
/// row, 0: none) has a non-numeric mag_z.
fs::path write_log(const std::string& name, long rows, long bad_row = 0) {
  const fs::path p = magcal::test::fresh_dir("reader_thread_" + name) / name;
  std::ofstream f(p);
  f << "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,decimal_year\n";
  char line[256];
  for (long i = 0; i < rows; ++i) {
    const double t = 0.01 * static_cast<double>(i);
    // Every 700th row has no reference heading; every 500th repeats the previous time.
    const double ti = i % 500 == 1 ? 0.01 * static_cast<double>(i - 1) : t;
    std::snprintf(line, sizeof line, "%.2f,%.4f,%.4f,%s,%s,%.3f,%.3f,51.08,%.6f,1100,2026.4\n", ti,
                  20.0 + 5.0 * std::sin(t), -3.0 + 4.0 * std::cos(t),
                  i + 1 == bad_row ? "x4" : std::to_string(40.0 + std::sin(0.3 * t)).c_str(),
                  i % 700 == 3 ? "" : std::to_string(std::fmod(7.0 * t, 360.0)).c_str(), 10.0 * std::sin(0.5 * t),
                  20.0 * std::cos(0.2 * t), -114.13 + 1e-4 * t);
    f << line;
  }
  return p;
}

struct Read {
  std::vector<LogSample> samples;
  LogSummary summary;
  std::string error;
  std::size_t evaluations{0};
};

Read read_all(const fs::path& p, bool thread) {
  const ModelOptions mo;
  const ReferenceField model = load_model(mo);
  LogSampleReader r(p.string(), LogOptions(), model, mo, false, thread);
  Read out;
  LogSample s;
  try {
    while (r.next(s)) out.samples.push_back(s);
  } catch (const InputError& e) {
    out.error = e.located();
  }
  out.summary = r.summary();
  out.evaluations = r.evaluations();
  return out;
}

bool same(const LogSample& a, const LogSample& b) {
  return a.record.line == b.record.line && a.record.time_s == b.record.time_s && a.record.mag_uT == b.record.mag_uT &&
         a.record.q_nb.coeffs() == b.record.q_nb.coeffs() && a.record.has_heading == b.record.has_heading &&
         a.record.lon_deg == b.record.lon_deg && a.sample.field_ned_uT == b.sample.field_ned_uT &&
         a.sample.q_nb.coeffs() == b.sample.q_nb.coeffs() && a.declination_deg == b.declination_deg;
}

}  // namespace

TEST_CASE("reader thread: the same samples and counters as the single-threaded reader", "[cli][reader_thread]") {
  const long rows = 3 * static_cast<long>(LogSampleReader::reader_batch_records) + 17;
  const fs::path p = write_log("good.csv", rows);
  const Read a = read_all(p, false), b = read_all(p, true);
  REQUIRE(a.error.empty());
  REQUIRE(b.error.empty());
  REQUIRE(a.samples.size() == static_cast<std::size_t>(rows));
  REQUIRE(b.samples.size() == a.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    INFO("sample " << i);
    REQUIRE(same(a.samples[i], b.samples[i]));
  }
  CHECK(a.summary.records == b.summary.records);
  CHECK(a.summary.duplicate_times == b.summary.duplicate_times);
  CHECK(a.summary.duplicate_times > 0);
  CHECK(a.summary.rows_without_heading == b.summary.rows_without_heading);
  CHECK(a.summary.rows_without_heading > 0);
  CHECK(a.summary.first_time_s == b.summary.first_time_s);
  CHECK(a.summary.last_time_s == b.summary.last_time_s);
  CHECK(a.evaluations == b.evaluations);
}

TEST_CASE("reader thread: the same first error at the same row, after the same samples", "[cli][reader_thread]") {
  const long bad = 2 * static_cast<long>(LogSampleReader::reader_batch_records) + 5;
  const fs::path p = write_log("bad.csv", bad + 3000, bad);
  const Read a = read_all(p, false), b = read_all(p, true);
  CHECK_FALSE(a.error.empty());
  CHECK(a.error.find(":" + std::to_string(bad + 1) + ":") != std::string::npos);  // header is line 1
  CHECK(b.error == a.error);
  CHECK(a.samples.size() == static_cast<std::size_t>(bad - 1));
  CHECK(b.samples.size() == a.samples.size());
  CHECK(b.summary.records == a.summary.records);
  // Destroying a reader whose thread is still ahead (not read to the end) must not hang.
  {
    const ModelOptions mo;
    LogSampleReader r(p.string(), LogOptions(), load_model(mo), mo, false, true);
    LogSample s;
    REQUIRE(r.next(s));
  }
}

#ifdef MAGCAL_CLI
TEST_CASE("reader thread: calibrate and heading outputs are byte-identical with --no-reader-thread",
          "[cli][reader_thread]") {
  const fs::path d = magcal::test::fresh_dir("cli_reader_thread");
  const std::string log = (d / "walk.csv").string();
  REQUIRE(magcal::test::run_cli("simulate --scenario dangling --duration-s 200 --rate-hz 50 --seed 4 -o '" + log + "'")
              .code == 0);
  const auto c1 = magcal::test::run_cli("calibrate '" + log + "' -o '" + (d / "t.json").string() + "' --report '" +
                                        (d / "tr.json").string() + "'");
  const auto c0 = magcal::test::run_cli("calibrate '" + log + "' -o '" + (d / "s.json").string() + "' --report '" +
                                        (d / "sr.json").string() + "' --no-reader-thread");
  INFO(c1.err << c0.err);
  REQUIRE(c1.code == 0);
  REQUIRE(c0.code == 0);
  CHECK(magcal::test::slurp(d / "t.json") == magcal::test::slurp(d / "s.json"));
  std::string rep = magcal::test::slurp(d / "sr.json");
  for (std::size_t p; (p = rep.find("s.json")) != std::string::npos;) rep.replace(p, 6, "t.json");
  CHECK(magcal::test::slurp(d / "tr.json") == rep);
  const auto h1 = magcal::test::run_cli("heading '" + log + "' --params '" + (d / "t.json").string() + "' -o '" +
                                        (d / "t.csv").string() + "'");
  const auto h0 = magcal::test::run_cli("heading '" + log + "' --params '" + (d / "t.json").string() + "' -o '" +
                                        (d / "s.csv").string() + "' --no-reader-thread");
  REQUIRE(h1.code == 0);
  REQUIRE(h0.code == 0);
  CHECK(magcal::test::slurp(d / "t.csv") == magcal::test::slurp(d / "s.csv"));
}
#endif
