#include "cmd_calibrate.hpp"
#include "text.hpp"

#include "atomic_output.hpp"
#include "batch.hpp"
#include "errors.hpp"
#include "log_samples.hpp"
#include "params_json.hpp"
#include "plot_reports.hpp"
#include "progress.hpp"
#include "quality_options.hpp"
#include "sample_spool.hpp"
#include "time_offset_option.hpp"

#include <CLI/CLI.hpp>

#include <magcal/calibrate.hpp>
#include <magcal/robust_fit.hpp>
#include <magcal/heading.hpp>
#include <magcal/mounting.hpp>
#include <magcal/unit_check.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <memory>
#include <sstream>
#include <thread>
#include <vector>

namespace magcal::cli {

namespace {

constexpr double log_median_min = 1e-3;
constexpr double log_median_step = 1.0025;


std::string deg(double v) { return fmt("%.0f°", v); }

/// The --robust sample set: every k-th sample of the spool (k = ceil(records / robust_max_samples)).
std::vector<Sample<double>> robust_set(SampleSpool& spool, long records) {
  const long stride = std::max(1L, (records + robust_max_samples - 1) / robust_max_samples);
  std::vector<Sample<double>> samples;
  samples.reserve(static_cast<std::size_t>(std::min(records, robust_max_samples)));
  spool.rewind();
  Sample<double> s;
  long i = 0;
  while (spool.next(s))
    if (i++ % stride == 0) samples.push_back(s);
  if (stride > 1)
    std::cerr << "magcal: warning: --robust uses every " << stride << "th record (" << samples.size()
              << " of " << records << ")\n";
  return samples;
}

/// The quality statistics of `cal` over every spooled sample (the last pass). The
/// samples are fed in two halves, each to its own accumulator, merged in order;
/// the second half runs on another thread when `two_threads`. The split does not
/// depend on `two_threads`, so neither do the statistics.
QualityAccumulator<double> quality_pass(SampleSpool& spool, const Calibration<double>& cal,
                                        const Eigen::Vector3d& local_field_offset_ned_uT, bool two_threads) {
  spool.end_writing();
  const std::uint64_t n = spool.size(), half = n / 2;
  QualityAccumulator<double> first(cal, local_field_offset_ned_uT), second(cal, local_field_offset_ned_uT);
  const auto feed = [&spool](QualityAccumulator<double>& q, std::uint64_t begin, std::uint64_t count) {
    SampleSpool::Range range = spool.range(begin, count);
    Sample<double> s;
    while (range.next(s)) q.add(s);
  };
  if (two_threads) {
    std::exception_ptr error;
    std::thread worker([&] {
      try {
        feed(second, half, n - half);
      } catch (...) {
        error = std::current_exception();
      }
    });
    try {
      feed(first, 0, half);
    } catch (...) {
      worker.join();
      throw;
    }
    worker.join();
    if (error) std::rethrow_exception(error);
  } else {
    feed(first, 0, half);
    feed(second, half, n - half);
  }
  first.merge(second);
  return first;
}

/// The reference tilt noise the fit corrected for, or what the residuals showed (empty: nothing to say).
std::string reference_tilt_line(const CalibrationVerdict<double>& v) {
  if (v.reference_tilt_estimated)
    return "  reference tilt noise: " + fmt("%.2f", v.reference_tilt.sigma_deg) +
           "° (1σ, pitch/roll) estimated from the residuals (the field moves across itself beyond the sensor noise), "
           "corrected for (errors in variables; --reference-tilt-sigma DEG states it, 0 turns it off)";
  if (v.reference_tilt_unstable)
    return "  reference tilt noise: " + fmt("%.2f", v.reference_tilt.sigma_deg) +
           "° (1σ) estimated from the residuals, not corrected for: the corrected fit did not settle (its residual "
           "grew beyond the noise's share); --reference-tilt-sigma DEG states one";
  if (v.reference_tilt_sigma_deg > 0)
    return "  reference tilt noise: " + fmt("%.2f", v.reference_tilt_sigma_deg) + "° (1σ, stated), corrected for";
  if (v.reference_tilt.sigma_deg > 0)
    return "  reference tilt noise: " + fmt("%.2f", v.reference_tilt.sigma_deg) +
           "° in the residuals, not significant (within what unequal noise on the axes or chance gives): "
           "not corrected for";
  return std::string();
}

void print_report(std::ostream& out, const CalibrateOptions& o, const ParamsDoc& doc, const CalibrationVerdict<double>& v,
                  const LogSummary& summary, const QualityReport& checks, bool written) {
  const FitResult<double>& r = v.fit;
  out << "magcal calibrate: " << o.input << ": " << summary.records << " records ("
      << (summary.records - summary.rows_without_heading) << " with reference heading)\n";
  if (doc.reference_field) {
    const ReferenceFieldDoc& f = *doc.reference_field;
    out << "reference field " << f.model << " at " << fmt("%.3f", f.decimal_year) << ", lat "
        << fmt("%.5f", f.lat_deg) << "°, lon " << fmt("%.5f", f.lon_deg) << "°, " << fmt("%.0f", f.alt_m)
        << " m: N " << fmt("%.3f", f.field_ned_uT.x()) << ", E " << fmt("%.3f", f.field_ned_uT.y()) << ", D "
        << fmt("%.3f", f.field_ned_uT.z()) << " µT, declination " << fmt("%.2f", f.declination_deg)
        << "°, inclination " << fmt("%.2f", f.inclination_deg) << "°\n";
  }
  out << "coverage: heading span " << deg(r.coverage.heading_span_deg) << ", pitch span "
      << deg(r.coverage.pitch_span_deg) << ", roll span " << deg(r.coverage.roll_span_deg) << ", "
      << r.coverage.n_samples << " samples\n";
  out << "fit: " << doc.fit << (o.fit == "auto" ? " (auto)" : "") << (o.robust ? ", robust" : "") << "\n";
  if (!doc.auto_reason.empty()) out << "  " << doc.auto_reason << "\n";
  out << "  bias (µT):        " << fmt("%9.3f", doc.bias_uT.x()) << " " << fmt("%9.3f", doc.bias_uT.y()) << " "
      << fmt("%9.3f", doc.bias_uT.z()) << "\n";
  for (int i = 0; i < 3; ++i)
    out << (i == 0 ? "  soft iron:        " : "                    ") << fmt("%9.5f", doc.soft_iron(i, 0)) << " "
        << fmt("%9.5f", doc.soft_iron(i, 1)) << " " << fmt("%9.5f", doc.soft_iron(i, 2)) << "\n";
  if (doc.residual_rms_uT)
    out << "  residual RMS (µT): " << fmt("%.3f", doc.residual_rms_uT->x()) << " "
        << fmt("%.3f", doc.residual_rms_uT->y()) << " " << fmt("%.3f", doc.residual_rms_uT->z()) << "\n";
  if (doc.time_offset) out << time_offset_line(*doc.time_offset) << "\n";
  if (doc.envelope) {
    const EnvelopeDoc& e = *doc.envelope;
    out << "  heading uncertainty of the calibration itself (1σ, from the parameters):";
    for (std::size_t i = 0; i < e.tilt_deg.size(); ++i)
      out << (i ? ", " : " ") << fmt("%.2f", e.heading_std_deg[i]) << "° "
          << (e.tilt_deg[i] == 0 ? std::string("level") : "at " + deg(e.tilt_deg[i]));
    double sigma_limit = o.limits.max_heading_sigma_deg;  // the heading_sigma check's limit when it ran
    for (const QualityCheck& c : checks.checks)
      if (c.name == "heading_sigma") sigma_limit = c.limit;
    out << "\n    trusted (within " << fmt("%.2f", sigma_limit) << "°) for tilts up to "
        << (e.trusted_tilt_deg >= 0 ? deg(e.trusted_tilt_deg) : std::string("none")) << "\n";
    out << "  expected heading accuracy per sample: " << fmt("%.2f", e.expected_heading_accuracy_deg)
        << "° (1σ: the calibration at tilts up to 20° with the reference, field, timing and site terms of these data)\n";
  }
  if (doc.local_field_offset_ned_uT) {
    const Eigen::Vector3d& d = *doc.local_field_offset_ned_uT;
    out << "  local field: model + (" << fmt("%.2f", d.x()) << ", " << fmt("%.2f", d.y()) << ", " << fmt("%.2f", d.z())
        << ") µT NED ± (" << fmt("%.2f", r.local_field_stddev_uT.x()) << ", " << fmt("%.2f", r.local_field_stddev_uT.y())
        << ", " << fmt("%.2f", r.local_field_stddev_uT.z())
        << "), estimated with the model as prior (an indoor/vehicle allowance; --no-local-field outdoors)\n";
  }
  if (const std::string t = reference_tilt_line(v); !t.empty()) out << t << "\n";
  out << "checks:\n";
  for (const QualityCheck& c : checks.checks) {
    char line[160];
    std::snprintf(line, sizeof line, "  %-4s %-22s %10.3f %-7s (%s %g)\n", c.passed ? "ok" : "FAIL", c.name.c_str(),
                  c.value, c.unit.c_str(), c.bound == CheckBound::maximum ? "max" : "min", c.limit);
    out << line;
    // A failed check, or one that passed beyond its bound (a span below the paper's
    // rule accepted by the heading σ): its message says why.
    const bool beyond = c.bound == CheckBound::maximum ? c.value > c.limit : c.value < c.limit;
    if (!c.passed || beyond) out << "       " << c.message << "\n";
  }
  if (checks.passed())
    out << "result: passed; wrote " << o.output << "\n";
  else
    out << "result: REJECTED (" << checks.failed_count() << " check(s) failed); "
        << (written ? "wrote " + o.output + " anyway (--force, \"passed\": false)" : o.output + " not written")
        << "\n";
}

}  // namespace

void LogMedian::add(double v) {
  if (!(v > 0.0) || !std::isfinite(v)) return;
  int b = static_cast<int>(std::floor(std::log(v / log_median_min) / std::log(log_median_step)));
  b = std::clamp(b, 0, bins - 1);
  ++counts_[static_cast<std::size_t>(b)];
  ++n_;
}

double LogMedian::median() const {
  if (n_ == 0) return 0.0;
  const std::uint64_t need = (n_ + 1) / 2;
  std::uint64_t cum = 0;
  for (int b = 0; b < bins; ++b) {
    cum += counts_[static_cast<std::size_t>(b)];
    if (cum >= need) return log_median_min * std::pow(log_median_step, b + 0.5);
  }
  return 0.0;
}

void setup_calibrate(CLI::App& app) {
  auto opt = std::make_shared<CalibrateOptions>();
  CLI::App* sub = app.add_subcommand(
      "calibrate",
      "Fit a magnetometer calibration from a log with a reference attitude (Wahdan et al.),\n"
      "check coverage and quality, and write the params JSON (docs/params.schema.json).");
  sub->add_option("log", opt->inputs,
                  "log CSV (docs/log-format.md); several logs or a directory of .csv logs: a batch, see -o")
      ->required()
      ->check(CLI::ExistingPath);
  sub->add_option("-o,--output", opt->output,
                  "params JSON to write; with several logs or a directory: an output directory, one "
                  "NAME.params.json per log NAME.csv")
      ->required();
  sub->add_option("-j,--jobs", opt->jobs, "batch: logs calibrated in parallel")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  sub->add_flag("!--no-reader-thread", opt->reader_thread,
                "use this thread only (default: a second thread parses the log while this one fits, "
                "and checks half of the samples in the quality pass; the results are identical)");
  sub->add_option("--fit", opt->fit,
                  "model: auto (lowest expected heading error among affine, diagonal, bias), diagonal "
                  "(the paper), affine, bias, sphere, ellipsoid")
      ->check(CLI::IsMember({"auto", "diagonal", "affine", "bias", "sphere", "ellipsoid"}))
      ->capture_default_str();
  add_model_options(*sub, opt->model);
  add_log_options(*sub, opt->log);
  add_coverage_options(sub, opt->coverage);
  sub->add_flag("--coverage-by-uncertainty", opt->coverage_by_uncertainty,
                "enough data = predicted heading uncertainty <= --max-heading-sigma (instead of the spans)");
  sub->add_flag("--robust", opt->robust,
                "Huber re-weighting against outliers (keeps at most " + std::to_string(robust_max_samples) +
                    " samples in memory)");
  CalibrationPrior<double>& pr = opt->prior;
  sub->add_flag("!--no-prior", pr.enabled,
                "plain least squares (the paper's method): no prior on the gains, cross terms and bias, and the "
                "model field taken as exact");
  sub->add_flag("!--no-local-field", pr.estimate_local_field,
                "take the model field as the local field (outdoors, away from steel); default: estimate the local "
                "field with the model as its prior");
  sub->add_option("--local-field-sigma", opt->local_field_sigma_uT,
                  "local-field allowance H,V (uT, 1 sigma, horizontal and down): the prior of the estimated local "
                  "field and the widening of the intensity/inclination checks [default: 3,5, indoor and vehicle "
                  "sites]")
      ->expected(2)->delimiter(',')->check(CLI::Range(0.0, 1000.0));
  sub->add_option("--prior-scale-sigma", pr.scale_sigma, "prior: gains 1 +- sigma")
      ->check(CLI::Range(1e-6, 10.0))->capture_default_str();
  sub->add_option("--prior-cross-sigma", pr.cross_sigma, "prior: cross terms 0 +- sigma")
      ->check(CLI::Range(1e-6, 10.0))->capture_default_str();
  sub->add_option("--prior-bias-sigma", pr.bias_sigma_uT, "prior: hard iron 0 +- sigma (uT)")
      ->check(CLI::Range(1e-3, 1e6))->capture_default_str();
  sub->add_option("--correlation-time", pr.correlation_time_s,
                  "count at most one independent sample per this many seconds (0: as measured from the residuals' "
                  "correlation); 1-2 s weighs the prior more when the reference's errors follow the motion")
      ->check(CLI::Range(0.0, 3600.0))->capture_default_str();
  sub->add_option("--reference-tilt-sigma", opt->reference_tilt_sigma,
                  "white-noise sigma of the reference pitch/roll (deg) the fit corrects for (errors in variables): "
                  "auto = estimated from a first fit's residuals (the field moved across itself beyond the sensor "
                  "noise) and corrected when significant; DEG = stated; 0 = no correction")
      ->check([](const std::string& v) -> std::string {
        double d = 0;
        return v == "auto" || (parse_finite(v, d) && d >= 0 && d <= 90) ? std::string()
                                                                       : "expected auto or degrees in [0, 90], got '" + v + "'";
      })
      ->capture_default_str();
  QualityLimits<double>& l = opt->limits;
  sub->add_option("--reference-heading-sigma", l.reference_heading_sigma_deg,
                  "stated accuracy of the log's reference heading (deg, 1 sigma): a term of the heading-error "
                  "budget, and the noise the fit corrects for (errors in variables)")
      ->check(CLI::Range(0.0, 90.0))->capture_default_str();
  add_quality_limit_options(sub, l);
  sub->add_flag("--force", opt->force, "write the params file even when rejected (with \"passed\": false)");
  sub->add_option("--report", opt->report,
                  "also write a JSON report (written even when rejected); batch: a directory, one "
                  "NAME.report.json per log");
  sub->add_option("--plot", opt->plot,
                  "also write an SVG figure: attitude coverage, residuals, calibrated field vs model (written "
                  "even when rejected); batch: a directory, one NAME.calibration.svg per log");
  add_time_offset_option(*sub, opt->time_offset);
  sub->add_flag("-q,--quiet", opt->quiet, "no progress bar and no report on stdout (errors and warnings only)");
  sub->callback([opt]() { run_calibrate_inputs(*opt); });
}

void run_calibrate_inputs(const CalibrateOptions& options) {
  if (!is_batch(options.inputs)) {
    CalibrateOptions o = options;
    o.input = options.inputs.at(0);
    run_calibrate(o);
    return;
  }
  const std::vector<BatchItem> items = expand_batch_inputs(options.inputs);
  prepare_output_dir(options.output, "-o/--output");
  if (!options.report.empty()) prepare_output_dir(options.report, "--report");
  if (!options.plot.empty()) prepare_output_dir(options.plot, "--plot");
  run_batch_logs("calibrate", items, options.jobs, [&](std::size_t i, std::ostream& out) {
    CalibrateOptions o = options;
    o.input = items[i].input;
    o.reader_thread = options.reader_thread && options.jobs == 1;  // the jobs use the cores
    o.output = batch_output_path(options.output, items[i].stem, ".params.json");
    if (!options.report.empty()) o.report = batch_output_path(options.report, items[i].stem, ".report.json");
    if (!options.plot.empty()) o.plot = batch_output_path(options.plot, items[i].stem, ".calibration.svg");
    o.progress = false;  // the logs may run concurrently: one bar each would garble the line
    run_calibrate(o, out);
  });
}

void run_calibrate(const CalibrateOptions& o) { run_calibrate(o, std::cout); }

void run_calibrate(const CalibrateOptions& o, std::ostream& report) {
  const ReferenceField model = load_model_for_log(o.model, o.input, o.log, !o.quiet);
  // One CSV pass: the later passes read the spool (the bar counts CSV bytes).
  ReadProgress progress(o.quiet || !o.progress, "calibrate", file_size_bytes(o.input));

  // The settings, first: the fit options decide which models pass 1 accumulates.
  CalibrateConfig<double> config;
  FitOptions<double>& fc = config.fit;
  if (o.fit != "auto") {
    FitKind k{};
    if (!parse_fit_kind(o.fit.c_str(), k)) throw CliError(exit_usage, "--fit: unknown model '" + o.fit + "'");
    fc.kind = k;
  }
  fc.coverage = o.coverage;
  fc.coverage_by_uncertainty = o.coverage_by_uncertainty;
  fc.robust = o.robust;
  fc.prior = o.prior;
  fc.prior.reference_heading_sigma_deg = o.limits.reference_heading_sigma_deg;  // the same stated σ
  if (o.reference_tilt_sigma != "auto") {  // stated (validated by the option's check)
    double d = 0;
    parse_finite(o.reference_tilt_sigma, d);
    fc.prior.reference_tilt_sigma_deg = d;
    fc.prior.estimate_reference_tilt = false;
  }
  if (o.local_field_sigma_uT.size() == 2) {
    fc.prior.local_horizontal_sigma_uT = o.local_field_sigma_uT[0];
    fc.prior.local_vertical_sigma_uT = o.local_field_sigma_uT[1];
  }
  const bool local_field = fc.prior.enabled && fc.prior.estimate_local_field;
  if (local_field && !(fc.prior.local_horizontal_sigma_uT > 0 && fc.prior.local_vertical_sigma_uT > 0))
    throw CliError(exit_usage, "--local-field-sigma: both sigmas must be > 0 (use --no-local-field for none)");
  config.limits = o.limits;
  config.limits.setting_name = calibrate_option_name;  // remedies name this command's options
  const FitOptions<double> fo = config.fit_options();

  // --time-offset (time_offset_option.hpp): the offset pass 1 applies (auto: from a pre-pass).
  TimeOffsetRun toff = plan_time_offset(o.time_offset, o.input, o.log, model, o.model);

  // Pass 1: the streaming fit and the unit check (only the models `fo` can choose);
  // every sample also goes to the spool, which the later passes read instead of the CSV.
  CalibrationAccumulator<double> acc(models_needed(fo));
  UnitCheck<double> units;
  MountingCheck<double> mounting;
  LogSummary summary;
  LogRecord first;
  SampleSpool spool(o.input);
  {
    LogSampleReader reader(o.input, o.log, model, o.model, true, o.reader_thread);
    reader.set_time_offset(toff.applied_s);
    LogSample ls;
    bool have_first = false;
    while (reader.next(ls)) {
      if (!have_first) first = ls.record;
      have_first = true;
      acc.add(ls.sample);
      units.add(ls.sample);
      mounting.add(ls.sample);
      spool.add(ls.sample);
    }
    summary = reader.summary();
    toff.rows_dropped = reader.time_offset_dropped();
  }
  finish_time_offset(toff, spool);
  // The time error left in the samples is a heading-budget term (quality.hpp).
  if (toff.after.ok() && toff.after.determined)
    config.limits.timing_error_s = std::hypot(toff.after.offset_s, toff.after.stddev_s);
  apply_unit_check(o.input, units, o.log);
  if (const std::string m = mounting_message(mounting.evaluate()); !m.empty())
    std::cerr << "magcal: warning: " << o.input << ": " << m << "\n";

  // Solve and judge: coverage, the fit, then quality over every record (pass 3).
  const auto quality = [&](const Calibration<double>& c, const Eigen::Vector3d& offset_ned_uT) {
    return quality_pass(spool, c, offset_ned_uT, o.reader_thread);
  };
  const auto robust_samples = o.robust ? robust_set(spool, summary.records) : std::vector<Sample<double>>{};
  const CalibrationVerdict<double> verdict =
      o.robust ? solve_and_judge([&](const FitOptions<double>& f) { return fit_calibration(robust_samples, f); }, fo,
                                 config.quality_limits(), quality)
               : calibrate(acc, config, quality);
  const FitResult<double>& r = verdict.fit;
  const Calibration<double>& cal = r.calibration;
  const QualityReport checks = verdict.checks();
  const bool passed = verdict.passed();

  // The params document.
  ReferenceFieldDoc rf;
  rf.model = model.name();
  rf.decimal_year = first.decimal_year;
  rf.date = o.log.date_text;
  rf.lat_deg = first.lat_deg;
  rf.lon_deg = first.lon_deg;
  rf.alt_m = first.alt_m;
  rf.field_ned_uT = acc.mean_field_ned();
  rf.declination_deg = rad_to_deg(declination_of(rf.field_ned_uT));
  rf.inclination_deg = rad_to_deg(inclination_of(rf.field_ned_uT));
  rf.total_uT = rf.field_ned_uT.norm();
  ParamsDoc doc = params_doc_of(verdict, rf);
  doc.time_offset = time_offset_doc(toff);

  const bool write = passed || o.force;
  // Build every output before writing any, so that a failure leaves none half-written.
  const std::string params_text = params_to_json(doc);
  std::string report_text;
  if (!o.report.empty()) {
    nlohmann::ordered_json j;
    j["input"] = o.input;
    j["records"] = summary.records;
    j["records_without_heading"] = summary.rows_without_heading;
    j["fit_status"] = to_string(r.status);
    j["fit_reason"] = r.reason;
    j["passed"] = passed;
    j["params_written"] = write;
    j["params_file"] = o.output;
    j["predicted_heading_sigma_deg"] = r.predicted_heading_sigma_deg;
    j["mag_noise_uT"] = r.mag_noise_uT;
    j["prior_used"] = r.prior_used;
    j["effective_samples"] = r.effective_samples;
    j["data_sigma_uT"] = r.data_sigma_uT;
    j["condition"] = r.condition;
    nlohmann::ordered_json cands = nlohmann::ordered_json::array();
    for (const FitCandidate<double>& c : r.candidates)
      cands.push_back({{"fit", to_string(c.kind)},
                       {"status", to_string(c.status)},
                       {"variance_deg2", c.variance_deg2},
                       {"model_bias2_deg2", c.model_bias2_deg2},
                       {"score_deg2", c.score_deg2}});
    j["candidates"] = cands;
    j["params"] = nlohmann::ordered_json::parse(params_text);
    report_text = j.dump(2) + "\n";
  }
  std::string plot_svg;
  if (!o.plot.empty()) {
    spool.rewind();
    plot_svg = render_calibration_plot(o.input, [&spool](Sample<double>& s) { return spool.next(s); }, cal,
                                       r.coverage, o.coverage,
                                       "fit " + doc.fit + (passed ? ": passed" : ": REJECTED"));
  }
  std::unique_ptr<AtomicOutputFile> params_file, report_file, plot_file;
  if (write) params_file = std::make_unique<AtomicOutputFile>(o.output);
  if (!o.report.empty()) report_file = std::make_unique<AtomicOutputFile>(o.report);
  if (!o.plot.empty()) plot_file = std::make_unique<AtomicOutputFile>(o.plot);
  if (params_file) params_file->write(params_text);
  if (report_file) report_file->write(report_text);
  if (plot_file) plot_file->write(plot_svg);
  if (params_file) params_file->commit();
  if (report_file) report_file->commit();
  if (plot_file) plot_file->commit();
  progress.bar().finish();

  if (!o.quiet) print_report(report, o, doc, verdict, summary, checks, write);
  if (!o.quiet && plot_file) report << "wrote plot: " << o.plot << "\n";
  report.flush();
  if (!passed) {
    // One failed check per line, after the verdict: readable in a terminal and in a batch log.
    std::string why;
    for (const QualityCheck& c : checks.checks)
      if (!c.passed) why += "\n  - " + c.message;
    throw CliError(exit_rejected, "calibration rejected" +
                                      (write ? " (" + o.output + " written anyway: --force)"
                                             : " (" + o.output + " not written)") +
                                      ":" + why);
  }
}

}  // namespace magcal::cli
