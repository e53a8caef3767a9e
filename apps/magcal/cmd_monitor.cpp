#include "cmd_monitor.hpp"

#include "atomic_output.hpp"
#include "errors.hpp"
#include "log_reader.hpp"
#include "log_samples.hpp"
#include "params_json.hpp"
#include "plot_reports.hpp"
#include "progress.hpp"
#include "quality_options.hpp"
#include "time_offset_option.hpp"

#include <CLI/CLI.hpp>

#include <magcal/field_cache.hpp>
#include <magcal/heading.hpp>
#include <magcal/time_offset.hpp>
#include <magcal/unit_check.hpp>

#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

namespace magcal::cli {

namespace fs = std::filesystem;

namespace {

/// Rounds for the JSON text (the values are finite: the library never emits NaN).
double r6(double v) { return std::isfinite(v) ? std::round(v * 1e6) / 1e6 : 0.0; }

/// An event's calibration as a params document (the one writer of every
/// calibration the tools emit; written out, it is a valid --params file). A
/// nonzero `applied_time_offset_s` (the pairing its samples were fed with) is
/// recorded as time_offset.applied_s, so that a later --params run pairs the same way.
nlohmann::ordered_json calibration_json(const OnlineEvent<double>& e, bool accepted, double applied_time_offset_s) {
  ParamsDoc doc;
  set_calibration(doc, e.calibration);
  if (e.heading_sigma_deg > 0) doc.heading_std_deg = e.heading_sigma_deg;
  doc.passed = accepted;
  if (applied_time_offset_s != 0) {
    TimeOffsetDoc t;
    t.mode = "given";
    t.applied_s = applied_time_offset_s;
    t.note = "the pairing magcal monitor fed this calibration's samples with";
    doc.time_offset = t;
  }
  return params_to_json_object(doc);
}

/// `m` with the noise a params file's calibration was accepted with (its expected
/// heading accuracy and the RMS field deviations of its checks), where recorded.
MonitorConfig<double> with_calibration_noise(MonitorConfig<double> m, const ParamsDoc& doc) {
  if (doc.envelope && doc.envelope->expected_heading_accuracy_deg > 0)
    m.heading_noise_sigma_deg = doc.envelope->expected_heading_accuracy_deg;
  double h = -1, v = -1;
  for (const CheckDoc& c : doc.checks) {
    if (c.name == "horizontal_diff_rms") h = c.value;
    if (c.name == "vertical_diff_rms") v = c.value;
  }
  if (h >= 0 && v >= 0 && std::isfinite(h) && std::isfinite(v))
    m.field_noise_uT = calibration_field_noise_uT(h, v, doc.envelope ? doc.envelope->predicted_deviation_uT : 0.0);
  return m;
}

}  // namespace

std::string event_json_line(const OnlineEvent<double>& e, double applied_time_offset_s,
                            std::optional<double> applied_from_now_s) {
  nlohmann::ordered_json j;
  j["time_s"] = r6(e.time_s);
  j["event"] = to_string(e.kind);
  j["state"] = to_string(e.state);
  j["reason"] = std::string(e.reason());
  switch (e.kind) {
    case OnlineEventKind::calibrated:
    case OnlineEventKind::refined:
    case OnlineEventKind::recalibrated: j["params"] = calibration_json(e, true, applied_time_offset_s); break;
    case OnlineEventKind::rejected:
      if (e.has_calibration) j["candidate"] = calibration_json(e, false, applied_time_offset_s);
      break;
    default: break;
  }
  if (e.has_calibration) {
    j["residual_rms_uT"] = r6(e.residual_rms_uT);
    j["samples"] = e.samples;
  }
  if (e.has_monitor) {
    nlohmann::ordered_json d;
    d["deviation_uT"] = r6(e.monitor.deviation_uT);
    d["intensity_diff_uT"] = r6(e.monitor.intensity_diff_uT);
    d["inclination_diff_deg"] = r6(e.monitor.inclination_diff_deg);
    if (e.monitor.has_heading) d["heading_diff_deg"] = r6(e.monitor.heading_diff_deg);
    d["onset_time_s"] = r6(e.monitor.onset_time_s);
    d["monitor_reason"] = to_string(e.monitor.reason);
    j["deviation"] = d;
  }
  if (e.has_time_offset) {  // the library's estimate is relative to the pairing it was fed
    nlohmann::ordered_json d;
    d["estimated_s"] = r6(applied_time_offset_s + e.time_offset_s);
    d["stddev_s"] = r6(e.time_offset_stddev_s);
    d["applied_s"] = r6(applied_time_offset_s);
    if (applied_from_now_s) d["applied_from_now_s"] = r6(*applied_from_now_s);
    j["time_offset"] = d;
  }
  // Replace invalid UTF-8 (a truncated reason) instead of throwing.
  return j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

std::string trace_header() { return "time_s,status,heading_ref_deg,heading_mag_deg,error_deg,heading_sigma_deg"; }

const char* trace_status(const OnlineCalibrator<double>& c) {
  if (!c.has_calibration()) return "uncalibrated";
  return c.state() == OnlineState::monitoring ? "ok" : "disturbed";
}

void setup_monitor(CLI::App& app) {
  auto opt = std::make_shared<MonitorOptions>();
  CLI::App* sub = app.add_subcommand(
      "monitor",
      "Replay a log through the online calibrator, causally (no look-ahead): calibrate as soon as\n"
      "the attitude coverage allows, check every candidate, watch the magnetic environment on\n"
      "every sample and recalibrate after a persistent change. Writes one JSON line per event.");
  sub->add_option("log", opt->log, "input log CSV (docs/log-format.md; '-' = stdin)")->required();
  sub->add_option("--params", opt->params, "initial calibration (params JSON from magcal calibrate): monitor from the start")
      ->check(CLI::ExistingFile);
  sub->add_option("-o,--output", opt->events,
                  "events as JSON Lines, each line written as the event happens ('-' = stdout); a file is "
                  "replaced from the first event on")
      ->required();
  sub->add_option("--trace", opt->trace,
                  "heading trace CSV: time_s,status,heading_ref_deg,heading_mag_deg,error_deg,heading_sigma_deg (written "
                  "atomically at the end)");
  sub->add_option("--plot", opt->plot,
                  "SVG figure: heading deviation (calibrated and raw − reference) and the events on a time "
                  "axis (written atomically at the end)");
  sub->add_option("--field-tolerance-nT", opt->field_tolerance_nT,
                  "largest change of the model field before it is re-evaluated (nT)")
      ->check(CLI::Range(0.001, 1000.0))
      ->capture_default_str();
  sub->add_option("--reference-heading-sigma", opt->reference_heading_sigma_deg,
                  "stated accuracy of the log's reference heading (deg, 1 sigma): the candidates' heading "
                  "budget and fit correction, and above 1 it widens the monitor's heading limits (6/4 deg at 1 deg)")
      ->check(CLI::Range(0.01, 90.0))->capture_default_str();
  sub->add_option("--time-offset", opt->time_offset,
                  "SECONDS: pair each reading at t with the attitude at t + SECONDS (negative: the magnetometer "
                  "lags the reference), e.g. the offset magcal calibrate estimated; rows whose shifted time falls "
                  "outside the log or in a gap of the reference are dropped; auto: from each time_offset event on "
                  "(the offset the monitor estimates while the heading is trusted), pair the rows with it; default: "
                  "the offset the --params calibration was fitted with, else 0 (the estimate is reported only)");
  add_coverage_options(sub, opt->coverage);
  add_quality_limit_options(sub, opt->limits);
  sub->add_flag("--no-refine", opt->no_refine, "keep the accepted calibration unless the environment changes");
  sub->add_flag("--force", opt->force,
                "start from a --params calibration even if it failed its quality checks (\"passed\": false)");
  sub->add_flag("-q,--quiet", opt->quiet, "no progress bar and no summary line on stderr");
  add_log_options(*sub, opt->log_options);
  add_model_options(*sub, opt->model);
  sub->callback([opt]() { run_monitor(*opt); });
}

EventStream::EventStream(std::string path) : path_(std::move(path)) {
  if (path_ == "-") {
    fd_ = STDOUT_FILENO;
    return;
  }
  // Fail before reading the input when the file could never be created.
  std::error_code ec;
  const fs::path dir = fs::path(path_).has_parent_path() ? fs::path(path_).parent_path() : fs::path(".");
  if (fs::is_directory(path_, ec)) throw CliError(exit_io, "cannot write " + path_ + ": is a directory");
  if (!fs::is_directory(dir, ec)) throw CliError(exit_io, "cannot write " + path_ + ": no directory " + dir.string());
  if (::access(dir.c_str(), W_OK) != 0)
    throw CliError(exit_io, "cannot write " + path_ + ": " + std::strerror(errno));
}

EventStream::~EventStream() {
  if (owns_fd_) ::close(fd_);
}

void EventStream::open() {
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd_ < 0) throw CliError(exit_io, "cannot write " + path_ + ": " + std::strerror(errno));
  owns_fd_ = true;
}

void EventStream::write_line(std::string line) {
  if (fd_ < 0) open();
  line += '\n';
  const char* p = line.data();
  std::size_t left = line.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw CliError(exit_io, "cannot write " + (path_ == "-" ? std::string("<stdout>") : path_) + ": " +
                                           std::strerror(errno));
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  ++lines_;
}

void EventStream::finish() {
  if (fd_ < 0) open();  // a run without events: an empty file
}

void run_monitor(const MonitorOptions& o) {
  OnlineConfig<double> cfg;
  cfg.refine = !o.no_refine;
  cfg.fit.coverage = o.coverage;
  cfg.limits = o.limits;
  cfg.limits.reference_heading_sigma_deg = o.reference_heading_sigma_deg;
  // Candidates' remedies name this command's options; the settings it has none for
  // (fit kind, local field) by the library's names.
  cfg.limits.setting_name = monitor_option_name;
  cfg.monitor.reference_heading_sigma_deg = o.reference_heading_sigma_deg;
  cfg.fit.prior.reference_heading_sigma_deg = o.reference_heading_sigma_deg;
  std::unique_ptr<OnlineCalibrator<double>> oc;
  ModelOptions model_opts = o.model;
  // --time-offset: seconds, auto, or not given (parsed before any output).
  std::optional<double> given_offset;
  const bool auto_offset = o.time_offset == "auto";
  if (!o.time_offset.empty()) given_offset = parse_time_offset(o.time_offset);
  double time_offset_s = given_offset.value_or(0.0);
  if (!o.params.empty()) {
    const ParamsDoc doc = read_params(o.params);
    time_offset_s = resolve_time_offset(given_offset, doc, o.params);
    require_passed(doc, o.params, o.force);
    // Monitor with the model the calibration was fitted with, unless --model names one.
    model_opts =
        with_recorded_model(o.model, doc.reference_field ? doc.reference_field->model : std::string(), o.params);
    // The monitor's limits follow the noise the calibration was accepted with.
    cfg.monitor = with_calibration_noise(cfg.monitor, doc);
    oc = std::make_unique<OnlineCalibrator<double>>(cfg, calibration_of(doc), doc.heading_std_deg.value_or(0.0),
                                                   doc.local_field_offset_ned_uT.value_or(Eigen::Vector3d::Zero()));
  } else {
    oc = std::make_unique<OnlineCalibrator<double>>(cfg);
  }
  // "auto" chooses on the first record's date (stdin cannot be read ahead):
  // the model is loaded there; a named model is loaded now.
  std::optional<CachedReferenceField> field;
  if (!is_auto_model(model_opts)) field.emplace(load_model(model_opts), o.field_tolerance_nT);
  if (!o.trace.empty() && o.trace == o.events) throw CliError(exit_usage, "--trace and -o must be different files");
  if (!o.plot.empty() && (o.plot == o.events || o.plot == o.trace))
    throw CliError(exit_usage, "--plot must name a file of its own (not the -o or --trace file)");
  EventStream events(o.events);
  std::unique_ptr<AtomicOutputFile> trace;
  if (!o.trace.empty()) {
    trace = std::make_unique<AtomicOutputFile>(o.trace);
    trace->stream() << trace_header() << "\n";
  }
  std::unique_ptr<AtomicOutputFile> plot_file;  // created now: an unwritable path fails before the replay
  std::unique_ptr<MonitorPlot> plot;
  if (!o.plot.empty()) {
    plot_file = std::make_unique<AtomicOutputFile>(o.plot);
    plot = std::make_unique<MonitorPlot>();
  }
  ReadProgress progress(o.quiet, "monitor", file_size_bytes(o.log));
  LogReader reader(o.log, o.log_options, stderr_warnings());

  long n = 0, n_events = 0, trusted = 0, calibrated_samples = 0;
  std::optional<double> pending_offset;  // --time-offset auto: the offset to pair the next rows with
  std::optional<double> unapplied_offset_s;  // the last time_offset event's offset, if not negligible and not applied
  int auto_switches = 0;
  bool have_place = false, warned_validity = false;
  double last_year = 0, last_alt = 0;
  LogRecord row;
  Sample<double> s;
  UnitCheck<double> units;  // decided once there is enough rotation (unit_check.hpp)
  bool units_done = false;
  char line[160];
  // One record, its attitude already re-paired when --time-offset is given.
  const auto process = [&](const LogRecord& rec) {
    if (!field) {
      std::string note;
      field.emplace(resolve_model(model_opts, rec.decimal_year, "the log's date", &note), o.field_tolerance_nT);
      if (!note.empty() && !o.quiet) std::cerr << "magcal: " << note << "\n";
    }
    const FieldValue& fv = field->evaluate(rec.decimal_year, rec.lat_deg, rec.lon_deg, rec.alt_m);
    // The validity depends only on date and height: check when either changed
    // (also between cache hits); with --allow-extrapolation warn once.
    if (!have_place || rec.decimal_year != last_year || rec.alt_m != last_alt) {
      have_place = true;
      last_year = rec.decimal_year;
      last_alt = rec.alt_m;
      if (!within_validity(field->field(), rec.decimal_year, rec.alt_m)) {  // the message is built only here
        const std::string where = validity_location(reader.file(), rec, field->field());
        if (check_validity(field->field(), model_opts, rec.decimal_year, rec.alt_m, where) && !warned_validity) {
          std::cerr << "magcal: warning: " << where
                    << validity_problem(field->field(), rec.decimal_year, rec.alt_m) << "; extrapolating\n";
          warned_validity = true;
        }
      }
    }
    s.time_s = rec.time_s;
    s.mag_raw_uT = rec.mag_uT;
    s.q_nb = rec.q_nb;
    s.field_ned_uT = fv.ned_uT();
    s.has_reference_heading = rec.has_heading;
    // The unit is decided mid-stream only on the field-change evidence (pairs of
    // well-separated attitudes): a sphere fitted to the first few hundred samples of
    // a slow turn about one axis can pass its own gates with a wrong radius (BROAD
    // trial 02: 0.18× the model field). The sphere still decides at the end of a log.
    if (!units_done) {
      units.add(s);
      if (units.samples() % 256 == 0) {
        const UnitCheckResult<double> u = units.evaluate();
        if (u.verdict != UnitVerdict::undetermined && u.evidence == UnitEvidence::field_change) {
          apply_unit_check(reader.file(), units, o.log_options);  // refuses before more events on a wrong unit
          units_done = true;
        }
      }
    }
    // Each event leaves at once, one write per line: a live stream never ends.
    for (const OnlineEvent<double>& e : oc->update(s)) {
      std::optional<double> from_now;
      if (e.kind == OnlineEventKind::time_offset && auto_offset && auto_switches < max_auto_time_offsets &&
          !negligible_time_offset(e.time_offset_s, e.time_offset_stddev_s) &&
          std::fabs(time_offset_s + e.time_offset_s) <= max_time_offset_s)
        from_now = pending_offset = time_offset_s + e.time_offset_s;
      if (e.kind == OnlineEventKind::time_offset) {
        unapplied_offset_s.reset();
        if (!from_now && !negligible_time_offset(e.time_offset_s, e.time_offset_stddev_s))
          unapplied_offset_s = time_offset_s + e.time_offset_s;
      }
      events.write_line(event_json_line(e, time_offset_s, from_now));
      if (plot) plot->add_event(e.time_s, to_string(e.kind));
      ++n_events;
    }
    ++n;
    if (oc->heading_trusted()) ++trusted;
    if (oc->has_calibration()) ++calibrated_samples;
    if (trace || plot) {
      const double decl = deg_to_rad(fv.declination_deg);
      const Eigen::Vector3d h = oc->apply(rec.mag_uT);
      const HeadingComparison<double> c = compare_heading(h, rec.mag_uT, rec.q_nb, decl);
      if (plot) plot->add(rec.time_s, c, rec.has_heading, oc->has_calibration(), oc->heading_trusted());
      if (!trace) return;
      // The expected heading σ of the current calibration (empty when none or unknown).
      char sigma[32] = "";
      if (const double sg = oc->expected_heading_sigma_deg(); sg > 0) std::snprintf(sigma, sizeof sigma, "%.4f", sg);
      if (rec.has_heading)
        std::snprintf(line, sizeof line, "%.6f,%s,%.4f,%.4f,%.4f,%s\n", rec.time_s, trace_status(*oc),
                      rad_to_deg(c.reference_rad), rad_to_deg(c.calibrated_rad), rad_to_deg(c.calibrated_error_rad),
                      sigma);
      else  // no reference heading: the magnetometer heading from tilt only, no error
        std::snprintf(line, sizeof line, "%.6f,%s,,%.4f,,%s\n", rec.time_s, trace_status(*oc),
                      rad_to_deg(c.calibrated_rad), sigma);
      trace->write(line);
    }
  };
  std::optional<AttitudeShifter<double, LogRecord>> shift;
  if (time_offset_s != 0) shift.emplace(time_offset_s);
  LogRecord shifted;
  Eigen::Quaterniond q_shifted;
  long shift_dropped = 0;  // by the shifters replaced by --time-offset auto
  const auto drain = [&]() {
    while (shift->pop(shifted, q_shifted, shifted.has_heading)) {
      shifted.q_nb = q_shifted;
      process(shifted);
    }
  };
  // --time-offset auto: the rows still held are paired the old way, the following
  // ones with the new offset (a new shifter drops about |offset| × rate rows at its
  // start, as at the start of a log); the calibrator's estimate starts over.
  const auto switch_offset = [&]() {
    if (shift) {
      shift->finish();
      drain();
      shift_dropped += shift->dropped_at_ends() + shift->dropped_in_gaps();
    }
    time_offset_s = *pending_offset;
    pending_offset.reset();
    ++auto_switches;
    shift.reset();
    if (time_offset_s != 0) shift.emplace(time_offset_s);
    oc->restart_time_offset();
    if (!o.quiet)
      std::fprintf(stderr, "magcal monitor: t=%.2f s: time offset %+.1f ms applied from here (--time-offset auto)\n",
                   row.time_s, 1000 * time_offset_s);
  };
  while (reader.next(row)) {
    if (!shift) {
      process(row);
    } else {
      shift->push(row, row.time_s, row.q_nb, row.has_heading);
      drain();
    }
    if (pending_offset) switch_offset();
  }
  if (shift) {
    shift->finish();
    drain();
  }
  if (!units_done) apply_unit_check(reader.file(), units, o.log_options);
  events.finish();
  if (plot)
    plot_file->write(plot->render("magcal monitor: heading deviation and events",
                                  o.log + " (" + std::to_string(n) + " samples, " + std::to_string(n_events) +
                                      " events, final state " + to_string(oc->state()) + ")"));
  if (trace) trace->commit();
  if (plot_file) plot_file->commit();
  progress.bar().finish();
  if (o.quiet) return;
  std::fprintf(stderr,
               "magcal monitor: %ld samples, %ld events, final state %s; heading trusted for %.1f %% of the "
               "samples, calibrated for %.1f %%; %ld candidate solves; model evaluated %zu times for %zu lookups\n",
               n, n_events, to_string(oc->state()), n ? 100.0 * double(trusted) / double(n) : 0.0,
               n ? 100.0 * double(calibrated_samples) / double(n) : 0.0, oc->solve_attempts(),
               field ? field->evaluations() : std::size_t(0), field ? field->calls() : std::size_t(0));
  if (shift || auto_switches > 0)
    std::fprintf(stderr, "magcal monitor: time offset %+.1f ms applied%s; %ld rows dropped (their shifted time outside "
                         "the log or in a gap of the reference)\n",
                 1000 * time_offset_s, auto_switches > 0 ? " at the end (--time-offset auto)" : "",
                 shift_dropped + (shift ? shift->dropped_at_ends() + shift->dropped_in_gaps() : 0));
  TimeOffsetEstimate<double> toff = oc->time_offset();
  if (toff.ok()) {
    toff.offset_s += time_offset_s;
    std::fprintf(stderr, "magcal monitor: time offset: %s (estimated %s%s%s)\n", describe_time_offset(toff).c_str(),
                 oc->has_calibration() ? "while the heading was trusted" : "before a calibration",
                 toff.determined ? "" : ", not determined: ",
                 toff.determined ? "" : toff.reason.c_str());
  } else {
    std::fprintf(stderr, "magcal monitor: time offset: not estimated (%s)\n", toff.reason.c_str());
  }
  if (unapplied_offset_s && !oc->has_calibration())
    std::fprintf(stderr,
                 "magcal monitor: no calibration was accepted, and the readings are paired with attitudes %.1f ms "
                 "off (the time_offset event): try --time-offset auto\n",
                 1000 * std::fabs(*unapplied_offset_s));
  if (!o.plot.empty()) std::fprintf(stderr, "wrote plot: %s\n", o.plot.c_str());
}

}  // namespace magcal::cli
