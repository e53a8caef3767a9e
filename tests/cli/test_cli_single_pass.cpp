// magcal calibrate parses the CSV once: pass 1 copies the samples to a
// SampleSpool (an unlinked temporary file) and the quality pass, the --robust
// subsample and the --plot figure read the spool. These tests check that the
// spool gives back every sample bit for bit, that passes over the spool equal
// passes over the log, that calibrate's outputs are identical with and without
// the reader thread (with --robust, --report, --plot), that no temporary file is
// left behind, and that an unusable TMPDIR is a clear error with no output.
#include "cli_support.hpp"
#include "errors.hpp"
#include "log_samples.hpp"
#include "plot_reports.hpp"
#include "sample_spool.hpp"

#include <magcal/quality.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <optional>
#include <thread>
#include <utility>
#include <string>
#include <vector>

#ifdef MAGCAL_CLI

namespace fs = std::filesystem;
using namespace magcal::cli;
using magcal::Sample;
using magcal::test::fresh_dir;
using magcal::test::run_cli;
using magcal::test::slurp;

namespace {

/// Sets TMPDIR for this process (and the CLI runs it starts) until destroyed.
class TmpdirOverride {
 public:
  explicit TmpdirOverride(const std::string& dir) {
    if (const char* old = std::getenv("TMPDIR")) old_ = old;
    ::setenv("TMPDIR", dir.c_str(), 1);
  }
  ~TmpdirOverride() {
    if (old_)
      ::setenv("TMPDIR", old_->c_str(), 1);
    else
      ::unsetenv("TMPDIR");
  }

 private:
  std::optional<std::string> old_;
};

std::size_t entries(const fs::path& d) {
  std::size_t n = 0;
  for (auto it = fs::directory_iterator(d); it != fs::directory_iterator(); ++it) ++n;
  return n;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_bits(const Sample<double>& a, const Sample<double>& b) {
  bool ok = same_bits(a.time_s, b.time_s) && a.has_reference_heading == b.has_reference_heading;
  for (int i = 0; i < 3; ++i)
    ok = ok && same_bits(a.mag_raw_uT(i), b.mag_raw_uT(i)) && same_bits(a.field_ned_uT(i), b.field_ned_uT(i));
  for (int i = 0; i < 4; ++i) ok = ok && same_bits(a.q_nb.coeffs()(i), b.q_nb.coeffs()(i));
  return ok;
}

/// Awkward values: more than two I/O buffers, ±0, subnormals, huge, tiny, no-heading rows.
std::vector<Sample<double>> awkward_samples(std::size_t n) {
  std::vector<Sample<double>> v(n);
  for (std::size_t i = 0; i < n; ++i) {
    Sample<double>& s = v[i];
    const double x = static_cast<double>(i);
    s.time_s = 0.01 * x + 1e-13;
    s.mag_raw_uT = Eigen::Vector3d(std::sin(x) * 1e5, i % 3 == 0 ? -0.0 : 1.0 / (x + 3.0),
                                i % 5 == 0 ? std::numeric_limits<double>::denorm_min() : -1e300);
    s.q_nb = Eigen::Quaterniond(std::cos(x), 0.1 * std::sin(x), -0.2, 1.0 / 3.0);
    s.field_ned_uT = Eigen::Vector3d(17.123456789012345, -x, 48.0 + 1e-12 * x);
    s.has_reference_heading = i % 7 != 3;
  }
  return v;
}

using magcal::test::sample_log;

}  // namespace

TEST_CASE("single pass: the spool gives back every sample bit for bit, pass after pass", "[cli][single_pass]") {
  const fs::path d = fresh_dir("single_pass_spool");
  TmpdirOverride tmp(d.string());
  const std::vector<Sample<double>> in = awkward_samples(25000);
  SampleSpool spool("test.csv");
  CHECK(entries(d) == 0);  // unlinked at once
  for (const Sample<double>& s : in) spool.add(s);
  CHECK(spool.size() == in.size());
  for (int pass = 0; pass < 2; ++pass) {
    spool.rewind();
    Sample<double> s;
    std::size_t i = 0, bad = 0;
    while (spool.next(s)) {
      if (i >= in.size() || !same_bits(s, in[i])) ++bad;
      ++i;
    }
    CHECK(i == in.size());
    CHECK(bad == 0);
    CHECK_FALSE(spool.next(s));
  }
  CHECK(entries(d) == 0);
}

TEST_CASE("single pass: spool ranges read their samples bit for bit, also two at once on two threads",
          "[cli][single_pass]") {
  const std::vector<Sample<double>> in = awkward_samples(25000);
  SampleSpool spool("test.csv");
  for (const Sample<double>& s : in) spool.add(s);
  CHECK_THROWS_AS(spool.range(0, 1), CliError);  // still writing
  spool.end_writing();
  CHECK_THROWS_AS(spool.add(in[0]), CliError);  // writing has ended
  CHECK(spool.size() == in.size());
  const auto read = [&](std::uint64_t first, std::uint64_t count, std::size_t& bad) {
    SampleSpool::Range r = spool.range(first, count);
    Sample<double> s;
    std::uint64_t i = 0;
    while (r.next(s)) {
      if (first + i >= in.size() || !same_bits(s, in[first + i])) ++bad;
      ++i;
    }
    return i;
  };
  // Range sizes around the reader's buffer (10922 records).
  for (const auto& [first, count] : std::vector<std::pair<std::uint64_t, std::uint64_t>>{
           {0, 25000}, {0, 0}, {24999, 1}, {10921, 2}, {5, 10922}, {7, 21845}, {25000, 0}}) {
    std::size_t bad = 0;
    CHECK(read(first, count, bad) == count);
    CHECK(bad == 0);
  }
  std::size_t bad1 = 0, bad2 = 0;
  std::uint64_t n2 = 0;
  std::thread other([&] { n2 = read(12500, 12500, bad2); });
  const std::uint64_t n1 = read(0, 12500, bad1);
  other.join();
  CHECK(n1 == 12500);
  CHECK(n2 == 12500);
  CHECK(bad1 + bad2 == 0);
  CHECK_THROWS_AS(spool.range(24000, 1001), CliError);
  CHECK_THROWS_AS(spool.range(25001, 0), CliError);
}

TEST_CASE("single pass: an empty spool reads back nothing", "[cli][single_pass]") {
  SampleSpool spool("empty.csv");
  spool.rewind();
  Sample<double> s;
  CHECK_FALSE(spool.next(s));
  CHECK(spool.size() == 0);
}

TEST_CASE("single pass: quality and plot over the spool equal the same passes over the log", "[cli][single_pass]") {
  const ModelOptions mo;
  const magcal::ReferenceField model = load_model(mo);
  magcal::Calibration<double> cal;
  cal.fit = magcal::FitKind::diagonal;
  cal.soft_iron = Eigen::Vector3d(1.05, 0.97, 1.01).asDiagonal();
  cal.bias_uT = Eigen::Vector3d(3.0, -7.5, 12.25);
  magcal::QualityAccumulator<double> from_log(cal), from_spool(cal);
  SampleSpool spool(sample_log());
  {
    LogSampleReader reader(sample_log(), LogOptions(), model, mo, false);
    LogSample ls;
    while (reader.next(ls)) {
      from_log.add(ls.sample);
      spool.add(ls.sample);
    }
  }
  REQUIRE(spool.size() > 1000);
  spool.rewind();
  Sample<double> s;
  while (spool.next(s)) from_spool.add(s);
  const magcal::QualityStats a = from_log.stats(), b = from_spool.stats();
  CHECK(a.samples == b.samples);
  CHECK(a.heading_samples == b.heading_samples);
  CHECK(same_bits(a.heading_mean_abs_deg, b.heading_mean_abs_deg));
  CHECK(same_bits(a.heading_p95_deg, b.heading_p95_deg));
  CHECK(same_bits(a.intensity_diff_uT, b.intensity_diff_uT));
  CHECK(same_bits(a.inclination_diff_deg, b.inclination_diff_deg));
  CHECK(same_bits(a.horizontal_diff_rms_uT, b.horizontal_diff_rms_uT));
  CHECK(same_bits(a.vertical_diff_rms_uT, b.vertical_diff_rms_uT));

  magcal::CoverageReport<double> cov;
  cov.heading_span_deg = 200;
  cov.pitch_span_deg = 30;
  cov.roll_span_deg = 40;
  const magcal::CoverageThresholds<double> req{};
  const std::string svg_log = render_calibration_plot(sample_log(), LogOptions(), model, mo, cal, cov, req, "t");
  spool.rewind();
  const std::string svg_spool =
      render_calibration_plot(sample_log(), [&spool](Sample<double>& x) { return spool.next(x); }, cal, cov, req, "t");
  CHECK(svg_log.size() > 1000);
  CHECK(svg_log == svg_spool);
}

TEST_CASE("single pass: calibrate outputs are identical with and without the reader thread", "[cli][single_pass]") {
  const fs::path d = fresh_dir("single_pass_threads");
  TmpdirOverride tmp((d / "tmp").string());
  fs::create_directories(d / "tmp");
  const fs::path log = d / "walk.csv";
  REQUIRE(run_cli("simulate --scenario dangling --duration-s 60 --seed 5 --attitude-columns quaternion -o '" +
                  log.string() + "'")
              .code == 0);
  for (const char* fl : {"--fit diagonal", "--fit auto --robust", "--fit affine --robust"}) {
    const std::string flags = fl;
    std::string out[2], params[2], report[2], plot[2];
    int code[2];
    for (int k = 0; k < 2; ++k) {
      const std::string args = "calibrate '" + log.string() + "' " + flags + (k ? " --no-reader-thread" : "") +
                               " -o '" + (d / "p.json").string() + "' --report '" + (d / "r.json").string() +
                               "' --plot '" + (d / "f.svg").string() + "'";
      const magcal::test::CliRun r = run_cli(args);
      INFO(args << "\n" << r.err);
      code[k] = r.code;
      out[k] = r.out;
      params[k] = slurp(d / "p.json");
      report[k] = slurp(d / "r.json");
      plot[k] = slurp(d / "f.svg");
      fs::remove(d / "p.json");
      fs::remove(d / "r.json");
      fs::remove(d / "f.svg");
    }
    INFO(flags);
    CHECK(code[0] == 0);
    CHECK(code[0] == code[1]);
    CHECK(out[0] == out[1]);
    CHECK_FALSE(params[0].empty());
    CHECK(params[0] == params[1]);
    CHECK(report[0] == report[1]);
    CHECK(plot[0].find("<svg") != std::string::npos);
    CHECK(plot[0] == plot[1]);
    CHECK(entries(d / "tmp") == 0);  // the spool left nothing behind
  }
}

TEST_CASE("single pass: an unusable TMPDIR is a clear error and writes no output", "[cli][single_pass]") {
  const fs::path d = fresh_dir("single_pass_no_tmp");
  TmpdirOverride tmp((d / "does-not-exist").string());
  const magcal::test::CliRun r = run_cli("calibrate '" + sample_log() + "' --fit diagonal -o '" +
                                         (d / "p.json").string() + "' --report '" + (d / "r.json").string() + "'");
  CHECK(r.code == exit_io);
  CHECK(r.err.find("temporary") != std::string::npos);
  CHECK(r.err.find("TMPDIR") != std::string::npos);
  CHECK_FALSE(fs::exists(d / "p.json"));
  CHECK_FALSE(fs::exists(d / "r.json"));
}

#endif  // MAGCAL_CLI
