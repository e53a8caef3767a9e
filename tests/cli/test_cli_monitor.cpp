// `magcal monitor`: events at the right time on a simulated log with a persistent
// change, none on a clean one, the heading trace, an initial params file, errors.
#include "cmd_monitor.hpp"
#include "cli_support.hpp"

#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

#ifdef MAGCAL_CLI

namespace fs = std::filesystem;

using magcal::test::fresh_dir;
using magcal::test::run_cli;
using magcal::test::slurp;

namespace {

std::vector<nlohmann::json> read_events(const fs::path& p) {
  std::ifstream f(p);
  std::vector<nlohmann::json> out;
  std::string line;
  while (std::getline(f, line)) out.push_back(nlohmann::json::parse(line));
  return out;
}

double first_time(const std::vector<nlohmann::json>& ev, const std::string& kind) {
  for (const auto& e : ev)
    if (e.at("event") == kind) return e.at("time_s").get<double>();
  return -1;
}

int count(const std::vector<nlohmann::json>& ev, const std::string& kind) {
  int n = 0;
  for (const auto& e : ev) n += e.at("event") == kind ? 1 : 0;
  return n;
}

const char* kSim = "simulate --scenario tumble --duration-s 90 --rate-hz 25 --seed 5";

/// `magcal monitor - -o OUT -q` as a child process whose standard input is a pipe
/// we write to (and, for OUT "-", whose standard output is a pipe we read).
struct LiveMonitor {
  pid_t pid{-1};
  int in_fd{-1};   // the child's stdin
  int out_fd{-1};  // the child's stdout ("-o -" only)

  explicit LiveMonitor(const std::string& out) {
    int in[2], o[2];
    REQUIRE(::pipe(in) == 0);
    REQUIRE(::pipe(o) == 0);
    pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
      ::dup2(in[0], STDIN_FILENO);
      if (out == "-") ::dup2(o[1], STDOUT_FILENO);
      ::close(in[0]); ::close(in[1]); ::close(o[0]); ::close(o[1]);
      ::execl(MAGCAL_CLI, MAGCAL_CLI, "monitor", "-", "-o", out.c_str(), "-q", static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(in[0]);
    ::close(o[1]);
    in_fd = in[1];
    out_fd = o[0];
  }
  void write_all(const std::string& text) const {
    const char* p = text.data();
    std::size_t left = text.size();
    while (left > 0) {
      const ssize_t n = ::write(in_fd, p, left);
      REQUIRE(n > 0);
      p += n;
      left -= static_cast<std::size_t>(n);
    }
  }
  /// Closes the input (end of stream), drains and closes the output, waits: the
  /// exit code, -1 for a signal.
  int finish() {
    if (in_fd >= 0) ::close(in_fd);
    in_fd = -1;
    if (out_fd >= 0) {
      char buf[4096];
      while (::read(out_fd, buf, sizeof buf) > 0) {
      }
      ::close(out_fd);
      out_fd = -1;
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  ~LiveMonitor() {
    if (pid > 0) finish();  // a failed REQUIRE: end the child, no zombie
  }
};

/// The sample walk's header and data rows [first, last) (0-based data rows), as
/// text; mag_x_offset_uT is added to their mag_x (a magnet near the sensor).
std::string walk_rows(std::size_t first, std::size_t last, double mag_x_offset_uT = 0) {
  std::ifstream in(magcal::test::source_dir() / "data/samples/dangling_walk.csv");
  std::string line, text;
  std::getline(in, line);
  if (first == 0) text = line + "\n";
  for (std::size_t i = 0; i < last && std::getline(in, line); ++i) {
    if (i < first) continue;
    if (mag_x_offset_uT != 0) {
      const std::size_t a = line.find(',') + 1, b = line.find(',', a);
      char x[32];
      std::snprintf(x, sizeof x, "%.6f", std::stod(line.substr(a, b - a)) + mag_x_offset_uT);
      line = line.substr(0, a) + x + line.substr(b);
    }
    text += line + "\n";
  }
  return text;
}

}  // namespace

TEST_CASE("magcal monitor - : events leave as they happen, before the input ends (file and stdout)",
          "[cli][monitor]") {
  // The sample walk's first event ("calibrated") is at 33.5 s, data row 1675; its
  // last row is 3000. 1700 rows go in, the input stays open: the event must be out.
  // From row 2000 (40 s) on a magnet adds 40 µT to x: the monitor's events follow.
  std::signal(SIGPIPE, SIG_IGN);  // a failed child must fail the checks, not kill the test
  const std::string head = walk_rows(0, 1700), tail = walk_rows(1700, 2000) + walk_rows(2000, 3000, 40.0);
  // The child needs milliseconds; 60 s is for a loaded machine.
  const auto deadline = [] { return std::chrono::steady_clock::now() + std::chrono::seconds(60); };
  SECTION("to a file: appended as JSON Lines") {
    const fs::path d = fresh_dir("cli_monitor_live_file");
    const fs::path ev = d / "events.jsonl";
    LiveMonitor m(ev.string());
    m.write_all(head);
    std::string seen;
    for (const auto end = deadline(); std::chrono::steady_clock::now() < end;) {
      seen = fs::exists(ev) ? slurp(ev) : std::string();
      if (seen.find('\n') != std::string::npos) break;
      ::usleep(20000);
    }
    INFO(seen);
    REQUIRE(seen.find('\n') != std::string::npos);  // the input is still open here
    const auto first = nlohmann::json::parse(seen.substr(0, seen.find('\n')));
    CHECK(first.contains("event"));  // a rejected candidate or the first calibration
    CHECK(first.at("time_s").get<double>() < 34.0);  // row 1700 is at 33.98 s
    m.write_all(tail);
    CHECK(m.finish() == 0);
    const std::string all = slurp(ev);
    CHECK(all.compare(0, seen.size(), seen) == 0);  // appended, not rewritten
    const auto events = read_events(ev);
    CHECK(events.size() >= 2);
  }
  SECTION("to standard output: one flushed line per event") {
    LiveMonitor m("-");
    m.write_all(head);
    std::string got;
    char buf[4096];
    for (const auto end = deadline(); got.find('\n') == std::string::npos && std::chrono::steady_clock::now() < end;) {
      pollfd p{m.out_fd, POLLIN, 0};
      if (::poll(&p, 1, 100) > 0) {
        const ssize_t n = ::read(m.out_fd, buf, sizeof buf);
        if (n <= 0) break;
        got.append(buf, static_cast<std::size_t>(n));
      }
    }
    INFO(got);
    REQUIRE(got.find('\n') != std::string::npos);  // before the end of the input
    CHECK(nlohmann::json::parse(got.substr(0, got.find('\n'))).contains("event"));
    m.write_all(tail);
    ::close(m.in_fd);
    m.in_fd = -1;
    for (ssize_t n; (n = ::read(m.out_fd, buf, sizeof buf)) > 0;) got.append(buf, static_cast<std::size_t>(n));
    CHECK(m.finish() == 0);
    CHECK(std::count(got.begin(), got.end(), '\n') >= 2);
  }
  std::signal(SIGPIPE, SIG_DFL);
}

TEST_CASE("magcal monitor: persistent change -> environment_changed, then recalibrated", "[cli][monitor]") {
  const fs::path d = fresh_dir("cli_monitor_change");
  const fs::path log = d / "log.csv", ev = d / "events.jsonl", tr = d / "trace.csv", err = d / "err.txt";
  REQUIRE(run_cli(std::string(kSim) + " --disturbance 40,inf,8,-6,5,body -o \"" + log.string() + "\"", err) == 0);
  REQUIRE(run_cli("monitor \"" + log.string() + "\" -o \"" + ev.string() + "\" --trace \"" + tr.string() + "\"", err) ==
          0);
  const std::string stderr_text = slurp(err);
  CHECK(stderr_text.find("model evaluated") != std::string::npos);
  const auto events = read_events(ev);
  for (const auto& e : events) {
    CHECK(e.contains("time_s"));
    CHECK(e.contains("reason"));
    CHECK(e.at("reason").get<std::string>().size() > 10);
  }
  REQUIRE(count(events, "calibrated") == 1);
  for (const auto& e : events)
    if (e.at("event") == "calibrated" || e.at("event") == "recalibrated") {
      REQUIRE(e.contains("params"));
      // The params document of `calibrate` (the one writer): bias, soft_iron, passed.
      CHECK(e.at("params").at("bias").size() == 3);
      CHECK(e.at("params").at("soft_iron").size() == 3);
      CHECK(e.at("params").at("format_version") == 1);
      CHECK(e.at("params").at("passed") == true);
      CHECK(e.at("samples").get<long>() > 0);
    }
  const double changed = first_time(events, "environment_changed");
  CHECK(changed >= 40.0);
  CHECK(changed <= 42.0);
  const double recal = first_time(events, "recalibrating");
  CHECK(recal >= 43.0);
  const double again = first_time(events, "recalibrated");
  CHECK(again > recal);
  // The trace: one row per sample, statuses in order uncalibrated → ok → disturbed → ok.
  std::ifstream t(tr);
  std::string line;
  std::getline(t, line);
  CHECK(line == "time_s,status,heading_ref_deg,heading_mag_deg,error_deg,heading_sigma_deg");
  long rows = 0, unc = 0, ok_before = 0, dist = 0, ok_after = 0;
  while (std::getline(t, line)) {
    ++rows;
    std::stringstream ss(line);
    std::string ts, st;
    std::getline(ss, ts, ',');
    std::getline(ss, st, ',');
    const double time = std::stod(ts);
    if (st == "uncalibrated") ++unc;
    if (st == "ok" && time < 40) ++ok_before;
    if (st == "disturbed" && time > 42 && time < again) ++dist;
    if (st == "ok" && time > again + 1) ++ok_after;
    CHECK((st == "ok" || st == "disturbed" || st == "uncalibrated"));
    // The expected heading σ: with a calibration, a few degrees; without one, empty.
    const std::string sigma = line.substr(line.rfind(',') + 1);
    if (st == "uncalibrated") CHECK(sigma.empty());
    else if (st == "ok") CHECK((!sigma.empty() && std::stod(sigma) > 0.5 && std::stod(sigma) < 10));
  }
  CHECK(rows == 90 * 25);
  CHECK(unc > 0);
  CHECK(ok_before > 0);
  CHECK(dist > 0);
  CHECK(ok_after > 0);
}

TEST_CASE("magcal monitor: clean log has no disturbance events, --params starts monitoring", "[cli][monitor]") {
  const fs::path d = fresh_dir("cli_monitor_clean");
  const fs::path log = d / "log.csv", ev = d / "events.jsonl", err = d / "err.txt", truth = d / "truth.json";
  REQUIRE(run_cli(std::string(kSim) + " -o \"" + log.string() + "\" --truth \"" + truth.string() + "\"", err) == 0);
  REQUIRE(run_cli("monitor \"" + log.string() + "\" -o \"" + ev.string() + "\"", err) == 0);
  auto events = read_events(ev);
  CHECK(count(events, "calibrated") == 1);
  CHECK(count(events, "disturbed") == 0);
  CHECK(count(events, "environment_changed") == 0);
  CHECK(count(events, "recalibrating") == 0);
  // Start from the first calibration (its event's params, written as they are
  // to a params file): no event at all with --no-refine, and the trace is "ok"
  // from the first sample.
  nlohmann::json params;
  for (const auto& e : events)
    if (e.at("event") == "calibrated") { params = e.at("params"); break; }
  REQUIRE(params.is_object());
  const fs::path pj = d / "initial.json", tr = d / "trace.csv";
  std::ofstream(pj) << params.dump(2) << "\n";
  REQUIRE(run_cli("monitor \"" + log.string() + "\" --params \"" + pj.string() + "\" --no-refine -o \"" + ev.string() +
                      "\" --trace \"" + tr.string() + "\"",
                  err) == 0);
  // At most the time offset of the input, which the simulator does not shift.
  events = read_events(ev);
  CHECK(events.size() <= 1);
  for (const auto& e : events) {
    CHECK(e.at("event") == "time_offset");
    const double dt = e.at("time_offset").at("estimated_s").get<double>();
    CHECK(std::abs(dt) <= 3 * e.at("time_offset").at("stddev_s").get<double>() + 0.002);
  }
  std::ifstream t(tr);
  std::string line;
  std::getline(t, line);
  std::getline(t, line);
  CHECK(line.find(",ok,") != std::string::npos);
}

namespace {

// Rows of a trace whose status is "ok", and their mean |error_deg|.
struct Trusted {
  long n{0};
  double mean_deg{0};
};
Trusted trusted_rows(const fs::path& trace, double after_s = -1e300) {
  std::ifstream t(trace);
  std::string line;
  std::getline(t, line);  // header
  double sum = 0;
  long n = 0;
  while (std::getline(t, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    if (f.size() >= 5 && f[1] == "ok" && !f[4].empty() && std::stod(f[0]) > after_s) {
      sum += std::abs(std::stod(f[4]));
      ++n;
    }
  }
  return Trusted{n, n ? sum / double(n) : 0.0};
}

// The bundled sample log with every attitude column moved k rows (k × 20 ms at
// 50 Hz) earlier: the reading at t then reflects the attitude logged at t − k × 20 ms.
void write_lagged_sample_log(const fs::path& path, int k) {
  std::ifstream in(magcal::test::sample_log());
  std::string columns, line;
  std::getline(in, columns);
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    rows.push_back(f);
  }
  REQUIRE(rows.size() > 100);
  // time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,decimal_year,qw,qx,qy,qz
  REQUIRE(columns.rfind("time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,", 0) == 0);
  std::ofstream out(path);
  out << columns << "\n";
  for (std::size_t i = 0; i + std::size_t(k) < rows.size(); ++i) {
    std::vector<std::string> f = rows[i];
    for (int c : {4, 5, 6, 11, 12, 13, 14}) f[std::size_t(c)] = rows[i + std::size_t(k)][std::size_t(c)];
    for (std::size_t c = 0; c < f.size(); ++c) out << (c ? "," : "") << f[c];
    out << "\n";
  }
}

}  // namespace

TEST_CASE("magcal monitor --time-offset auto: the reported lag re-pairs the rows after it", "[cli][monitor]") {
  // A calibration of the sample log as logged, monitored on the log with a 40 ms lag.
  const fs::path d = fresh_dir("cli_monitor_time_offset_auto");
  const fs::path lagged = d / "lagged.csv", err = d / "err.txt", pj = d / "params.json";
  write_lagged_sample_log(lagged, 2);
  REQUIRE(run_cli("calibrate \"" + magcal::test::sample_log() + "\" -q -o \"" + pj.string() + "\"", err) == 0);
  const fs::path ev0 = d / "plain.jsonl", ev1 = d / "auto.jsonl", t0 = d / "plain.csv", t1 = d / "auto.csv";
  REQUIRE(run_cli("monitor \"" + lagged.string() + "\" --params \"" + pj.string() + "\" --no-refine -o \"" +
                      ev0.string() + "\" --trace \"" + t0.string() + "\"",
                  err) == 0);
  REQUIRE(run_cli("monitor \"" + lagged.string() + "\" --params \"" + pj.string() + "\" --no-refine --time-offset auto -o \"" +
                      ev1.string() + "\" --trace \"" + t1.string() + "\"",
                  err) == 0);
  const std::string said = slurp(err);
  INFO(said);
  CHECK(said.find("applied from here (--time-offset auto)") != std::string::npos);
  // Reported (both runs) and, with auto, applied from the event on: within 3σ and
  // the wide difference's few-percent dilution of −40 ms.
  double plain_s = 0, from_now_s = 0, at_s = 0;
  for (const auto& e : read_events(ev0))
    if (e.at("event") == "time_offset") plain_s = e.at("time_offset").at("estimated_s").get<double>();
  for (const auto& e : read_events(ev1))
    if (e.at("event") == "time_offset" && e.at("time_offset").contains("applied_from_now_s")) {
      from_now_s = e.at("time_offset").at("applied_from_now_s").get<double>();
      at_s = e.at("time_s").get<double>();
    }
  CHECK(plain_s == Approx(from_now_s));
  CHECK(from_now_s < -0.025);
  CHECK(from_now_s > -0.045);
  // After it the calibrated heading follows the reference more closely.
  const Trusted e0 = trusted_rows(t0, at_s + 1), e1 = trusted_rows(t1, at_s + 1);
  REQUIRE(e0.n > 100);
  REQUIRE(e1.n > 100);
  INFO("mean |heading error| after the event: as logged " << e0.mean_deg << " deg, re-paired " << e1.mean_deg << " deg");
  CHECK(e1.mean_deg < 0.8 * e0.mean_deg);
}

TEST_CASE("magcal monitor: BROAD trial 07's lag is reported before a calibration; --time-offset auto calibrates it",
          "[cli][monitor][real]") {
  MAGCAL_REQUIRE_SHARED();
  const fs::path log = magcal::test::shared_dir() / "data/real/broad/broad_07_undisturbed_fast_rotation_B.csv";
  if (!fs::exists(log)) {
    WARN("SKIPPED: " << log.string() << " is absent");
    return;
  }
  // Fast rotation with a 15 ms lag (calibrate's estimate): every candidate fails its
  // residual and horizontal-field checks as logged.
  const fs::path d = fresh_dir("cli_monitor_broad07");
  const fs::path ev0 = d / "plain.jsonl", ev1 = d / "auto.jsonl", err = d / "err.txt";
  REQUIRE(run_cli("monitor \"" + log.string() + "\" -o \"" + ev0.string() + "\"", err) == 0);
  const std::string said = slurp(err);
  INFO(said);
  CHECK(said.find("try --time-offset auto") != std::string::npos);
  const auto plain = read_events(ev0);
  CHECK(count(plain, "calibrated") == 0);
  REQUIRE(count(plain, "time_offset") == 1);
  for (const auto& e : plain)
    if (e.at("event") == "time_offset") {
      const double est = e.at("time_offset").at("estimated_s").get<double>();
      CHECK(est < -0.010);  // first order, with the joint fit's own calibration: 15–20 ms
      CHECK(est > -0.025);
      CHECK(e.at("time_s").get<double>() < 60.0);
    }
  REQUIRE(run_cli("monitor \"" + log.string() + "\" --time-offset auto -o \"" + ev1.string() + "\"", err) == 0);
  const auto fixed = read_events(ev1);
  REQUIRE(count(fixed, "calibrated") == 1);
  CHECK(first_time(fixed, "calibrated") > first_time(fixed, "time_offset"));
  CHECK(first_time(fixed, "calibrated") < 90.0);
  CHECK(count(fixed, "environment_changed") == 0);
}

TEST_CASE("magcal monitor --time-offset: a lagging magnetometer is paired with its own attitude", "[cli][monitor]") {
  // (and a --params calibration fitted with an offset brings it along)
  // The bundled sample log with every attitude column moved 5 rows (0.1 s at 50 Hz)
  // earlier: the reading at t then reflects the attitude logged at t − 0.1 s.
  const fs::path d = fresh_dir("cli_monitor_time_offset");
  const fs::path lagged = d / "lagged.csv", err = d / "err.txt", ev = d / "events.jsonl";
  write_lagged_sample_log(lagged, 5);
  const fs::path t0 = d / "orig.csv", t1 = d / "lagged_trace.csv", t2 = d / "shifted_trace.csv";
  REQUIRE(run_cli("monitor \"" + magcal::test::sample_log() + "\" -q -o \"" + ev.string() + "\" --trace \"" +
                      t0.string() + "\"", err) == 0);
  REQUIRE(run_cli("monitor \"" + lagged.string() + "\" -q -o \"" + ev.string() + "\" --trace \"" + t1.string() + "\"",
                  err) == 0);
  REQUIRE(run_cli("monitor \"" + lagged.string() + "\" --time-offset=-0.1 -o \"" + ev.string() + "\" --trace \"" +
                      t2.string() + "\"",
                  err) == 0);
  const std::string said = slurp(err);
  INFO(said);
  CHECK(said.find("time offset -100.0 ms applied; 5 rows dropped") != std::string::npos);
  // Its calibrations record the pairing, so that one saved as a --params file brings it along.
  long recorded = 0;
  for (const auto& e : read_events(ev))
    if (e.contains("params")) {
      CHECK(e.at("params").at("time_offset").at("applied_s").get<double>() == -0.1);
      ++recorded;
    }
  CHECK(recorded >= 1);
  const Trusted e0 = trusted_rows(t0), e1 = trusted_rows(t1), e2 = trusted_rows(t2);
  INFO("trusted rows / mean error: original " << e0.n << " / " << e0.mean_deg << ", lagged " << e1.n << " / "
                                                << e1.mean_deg << ", re-paired " << e2.n << " / " << e2.mean_deg);
  // The re-pairing restores the original pairs (exact rows, no interpolation).
  CHECK(e2.n > 1000);
  CHECK(std::abs(e2.n - e0.n) <= 10);
  CHECK(e2.mean_deg < 1.1 * e0.mean_deg);
  // Left lagged, no candidate passes its checks (or, if one did, its heading is worse).
  CHECK((e1.n == 0 || e1.mean_deg > 1.5 * e2.mean_deg));
  // A calibration fitted on re-paired readings brings its offset to the monitor
  // (time_offset.applied_s), unless --time-offset overrides it.
  const fs::path pj = d / "params.json";
  REQUIRE(run_cli("calibrate \"" + lagged.string() + "\" --time-offset=-0.1 -q -o \"" + pj.string() + "\"", err) == 0);
  REQUIRE(run_cli("monitor \"" + lagged.string() + "\" --params \"" + pj.string() + "\" -o \"" + ev.string() + "\"",
                  err) == 0);
  CHECK(slurp(err).find("time offset -100.0 ms applied") != std::string::npos);
  REQUIRE(run_cli("monitor \"" + lagged.string() + "\" --params \"" + pj.string() + "\" --time-offset 0 -o \"" +
                      ev.string() + "\"",
                  err) == 0);
  CHECK(slurp(err).find("ms applied") == std::string::npos);
  // `heading` likewise: the calibration's offset by default, --time-offset 0 to compare.
  const fs::path tr = d / "heading.csv", sum0 = d / "sum0.json", sum1 = d / "sum1.json";
  const fs::path report = d / "report.txt";
  REQUIRE(run_cli("heading \"" + lagged.string() + "\" --params \"" + pj.string() + "\" -o \"" + tr.string() +
                      "\" --summary \"" + sum1.string() + "\"",
                  report, err) == 0);
  CHECK(slurp(report).find("time offset -100.0 ms applied (the calibration's): 5 rows") != std::string::npos);
  REQUIRE(run_cli("heading \"" + lagged.string() + "\" --params \"" + pj.string() + "\" --time-offset 0 -o \"" +
                      tr.string() + "\" --summary \"" + sum0.string() + "\"",
                  err) == 0);
  const nlohmann::json j1 = nlohmann::json::parse(slurp(sum1)), j0 = nlohmann::json::parse(slurp(sum0));
  CHECK(j1.at("time_offset_applied_s").get<double>() == -0.1);
  CHECK_FALSE(j0.contains("time_offset_applied_s"));
  CHECK(j1.at("calibrated").at("mean_abs_deg").get<double>() < j0.at("calibrated").at("mean_abs_deg").get<double>());
  // Out of range: a usage error before any output.
  const fs::path none = d / "none.jsonl";
  CHECK(run_cli("monitor \"" + lagged.string() + "\" --time-offset 2 -o \"" + none.string() + "\"", err) == 2);
  CHECK_FALSE(fs::exists(none));
}

TEST_CASE("magcal monitor: a bad log fails with file:line and leaves no output", "[cli][monitor]") {
  const fs::path d = fresh_dir("cli_monitor_bad");
  const fs::path log = d / "log.csv", ev = d / "events.jsonl", err = d / "err.txt";
  std::ofstream(log) << "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,decimal_year\n"
                     << "0,10,1,40,0,0,0,51,-114,1000,2026.5\n"
                     << "0.1,10,x,40,0,0,0,51,-114,1000,2026.5\n";
  CHECK(run_cli("monitor \"" + log.string() + "\" -o \"" + ev.string() + "\"", err) == 3);
  CHECK(slurp(err).find("log.csv:3:") != std::string::npos);
  CHECK_FALSE(fs::exists(ev));
}

TEST_CASE("magcal monitor: event JSON line of a monitor event", "[cli][monitor]") {
  magcal::OnlineEvent<double> e;
  e.kind = magcal::OnlineEventKind::disturbed;
  e.state = magcal::OnlineState::disturbed;
  e.time_s = 12.5;
  std::snprintf(e.reason_text.data(), e.reason_text.size(), "%s", "the field intensity deviates from the model");
  e.has_monitor = true;
  e.monitor.deviation_uT = 6.5;
  const auto j = nlohmann::json::parse(magcal::cli::event_json_line(e));
  CHECK(j.at("event") == "disturbed");
  CHECK(j.at("state") == "disturbed");
  CHECK(j.at("time_s").get<double>() == 12.5);
  CHECK(j.at("deviation").at("deviation_uT").get<double>() == 6.5);
  CHECK_FALSE(j.contains("params"));
  CHECK_FALSE(j.contains("time_offset"));
}

TEST_CASE("magcal monitor: event JSON line of a time offset adds the applied offset", "[cli][monitor]") {
  magcal::OnlineEvent<double> e;
  e.kind = magcal::OnlineEventKind::time_offset;
  e.state = magcal::OnlineState::monitoring;
  e.has_time_offset = true;
  e.time_offset_s = -0.004;
  e.time_offset_stddev_s = 0.002;
  const auto j = nlohmann::json::parse(magcal::cli::event_json_line(e, -0.025));
  CHECK(j.at("event") == "time_offset");
  CHECK(j.at("time_offset").at("estimated_s").get<double>() == Approx(-0.029));
  CHECK(j.at("time_offset").at("stddev_s").get<double>() == Approx(0.002));
  CHECK(j.at("time_offset").at("applied_s").get<double>() == Approx(-0.025));
}


TEST_CASE("magcal monitor: the candidates' limits are options, and the remedies name them", "[cli][monitor]") {
  const fs::path d = fresh_dir("cli_monitor_limits");
  const fs::path log = d / "flat.csv", events = d / "events.jsonl";
  // A walk with 5° of pitch and roll: the candidates' heading σ is just above its limit.
  REQUIRE(run_cli("simulate --scenario dangling --seed 5 --swing-deg 2 --heading-turn-deg 70 -o " + log.string()).code ==
          0);
  const auto count = [](const std::string& text, const std::string& what) {
    int n = 0;
    for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
    return n;
  };
  magcal::test::CliRun r = run_cli("monitor " + log.string() + " -o " + events.string() + " -q");
  REQUIRE(r.code == 0);
  std::string text = slurp(events);
  INFO(text);
  CHECK(count(text, "\"event\":\"calibrated\"") == 0);
  CHECK(text.find("or lower --min-pitch-span") != std::string::npos);
  CHECK(text.find("or raise --max-heading-sigma") != std::string::npos);
  CHECK(text.find("CoverageThresholds::") == std::string::npos);
  CHECK(text.find("QualityLimits::") == std::string::npos);
  r = run_cli("monitor " + log.string() + " -o " + events.string() + " -q --max-heading-sigma 20");
  REQUIRE(r.code == 0);
  CHECK(count(slurp(events), "\"event\":\"calibrated\"") == 1);
  r = run_cli("monitor " + log.string() + " -o " + events.string() + " -q --max-heading-sigma -1");
  CHECK(r.code == 2);
}
#endif  // MAGCAL_CLI
