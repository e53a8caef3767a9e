#include "cmd_heading.hpp"

#include "atomic_output.hpp"
#include "batch.hpp"
#include "errors.hpp"
#include "fixed_format.hpp"
#include "log_samples.hpp"
#include "params_json.hpp"
#include "plot_reports.hpp"
#include "progress.hpp"
#include "time_offset_option.hpp"

#include <CLI/CLI.hpp>

#include <magcal/calibration.hpp>
#include <magcal/frames.hpp>
#include <magcal/heading.hpp>
#include <magcal/unit_check.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

namespace magcal::cli {

namespace {

nlohmann::ordered_json stats_json(const HeadingErrorStats& s) {
  nlohmann::ordered_json j;
  j["samples"] = s.count();
  j["mean_abs_deg"] = s.mean_abs_deg();
  j["rms_deg"] = s.rms_deg();
  j["p95_abs_deg"] = s.p95_deg();
  j["max_abs_deg"] = s.max_abs_deg();
  return j;
}

/// A limit as the user wrote it, without trailing zeros ("8", "7.5").
std::string fixed_deg(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

void print_stats(std::ostream& out, const char* name, const HeadingErrorStats& s) {
  char line[160];
  std::snprintf(line, sizeof line, "  %-11s %8.3f %8.3f %8.3f %8.3f\n", name, s.mean_abs_deg(), s.rms_deg(),
                s.p95_deg(), s.max_abs_deg());
  out << line;
}

}  // namespace

void HeadingErrorStats::add(double e) {
  if (!std::isfinite(e)) return;
  hist_.add(std::abs(e));
  sum_abs_ += std::abs(e);
  sum_sq_ += e * e;
}

double HeadingErrorStats::mean_abs_deg() const {
  return count() ? sum_abs_ / static_cast<double>(count()) : 0.0;
}

double HeadingErrorStats::rms_deg() const {
  return count() ? std::sqrt(sum_sq_ / static_cast<double>(count())) : 0.0;
}

std::string heading_trace_header() {
  return "time_s,heading_ref_deg,heading_raw_deg,heading_mag_deg,error_deg,raw_error_deg,pitch_deg,roll_deg,"
         "in_stats,tilt_deg,heading_sigma_deg,in_envelope";
}

void setup_heading(CLI::App& app) {
  auto opt = std::make_shared<HeadingOptions>();
  CLI::App* sub = app.add_subcommand(
      "heading",
      "Apply a calibration to a log: per-row magnetometer heading (raw and calibrated, tilt-compensated)\n"
      "against the log's reference heading, and error statistics.");
  sub->add_option("log", opt->inputs,
                  "log CSV (docs/log-format.md); several logs or a directory of .csv logs: a batch, see -o")
      ->required()
      ->check(CLI::ExistingPath);
  sub->add_option("--params", opt->params, "params JSON written by magcal calibrate")->required();
  sub->add_option("-o,--output", opt->output,
                  "trace CSV to write ('-': stdout); with several logs or a directory: an output directory, "
                  "one NAME.heading.csv per log NAME.csv")
      ->required();
  sub->add_option("--summary", opt->summary,
                  "also write the statistics as JSON; batch: a directory, one NAME.summary.json per log");
  sub->add_option("-j,--jobs", opt->jobs, "batch: logs processed in parallel")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  sub->add_flag("!--no-reader-thread", opt->reader_thread,
                "parse the log on this thread only (default: a second thread parses while this one computes; "
                "the results are identical)");
  sub->add_option("--max-abs-pitch", opt->max_abs_pitch_deg,
                  "leave rows with |pitch| above this (deg) out of the statistics (kept in the trace, "
                  "in_stats = 0)")
      ->check(CLI::Range(0.0, 90.0));
  sub->add_option("--time-offset", opt->time_offset_s,
                  "pair each reading at t with the attitude at t + SECONDS (negative: the magnetometer lags); "
                  "default: the offset the calibration was fitted with (params time_offset.applied_s), else 0")
      ->check(CLI::Range(-max_time_offset_s, max_time_offset_s));
  sub->add_option("--plot", opt->plot,
                  "also write an SVG figure: headings over time and the error panel; batch: a directory, one "
                  "NAME.heading.svg per log");
  sub->add_flag("--force", opt->force,
                "apply the calibration even if it failed its quality checks (\"passed\": false in the params file)");
  sub->add_flag("-q,--quiet", opt->quiet, "no progress bar and no statistics table (errors and warnings only)");
  add_model_options(*sub, opt->model);  // default: the params file's reference_field.model
  add_log_options(*sub, opt->log);
  sub->callback([opt]() { run_heading_inputs(*opt); });
}

void run_heading_inputs(const HeadingOptions& options) {
  if (!is_batch(options.inputs)) {
    HeadingOptions o = options;
    o.input = options.inputs.at(0);
    run_heading(o);
    return;
  }
  if (options.output == "-")
    throw CliError(exit_usage, "-o -: with several logs (or a directory) -o must be an output directory");
  const std::vector<BatchItem> items = expand_batch_inputs(options.inputs);
  prepare_output_dir(options.output, "-o/--output");
  if (!options.summary.empty()) prepare_output_dir(options.summary, "--summary");
  if (!options.plot.empty()) prepare_output_dir(options.plot, "--plot");
  run_batch_logs("heading", items, options.jobs, [&](std::size_t i, std::ostream& out) {
    HeadingOptions o = options;
    o.input = items[i].input;
    o.reader_thread = options.reader_thread && options.jobs == 1;  // the jobs use the cores
    o.output = batch_output_path(options.output, items[i].stem, ".heading.csv");
    if (!options.summary.empty()) o.summary = batch_output_path(options.summary, items[i].stem, ".summary.json");
    if (!options.plot.empty()) o.plot = batch_output_path(options.plot, items[i].stem, ".heading.svg");
    o.progress = false;  // the logs may run concurrently: one bar each would garble the line
    run_heading(o, out);
  });
}

void run_heading(const HeadingOptions& o) { run_heading(o, o.output == "-" ? std::cerr : std::cout); }

void run_heading(const HeadingOptions& o, std::ostream& report) {
  const ParamsDoc doc = read_params(o.params);
  require_passed(doc, o.params, o.force);
  const Calibration<double> cal = calibration_of(doc);
  // The model the calibration was fitted with, unless --model names one.
  const ModelOptions model_opts =
      with_recorded_model(o.model, doc.reference_field ? doc.reference_field->model : std::string(), o.params);
  const ReferenceField model = load_model_for_log(model_opts, o.input, o.log, !o.quiet);
  const double time_offset_s = resolve_time_offset(o.time_offset_s, doc, o.params);
  long shifted_dropped = 0;
  ReadProgress progress(o.quiet || !o.progress, "heading", file_size_bytes(o.input));
  // The figure is fed in the same pass as the trace (the same numbers).
  std::unique_ptr<HeadingPlot> plot_data;
  if (!o.plot.empty()) plot_data = std::make_unique<HeadingPlot>();

  HeadingErrorStats cal_stats, raw_stats;
  long rows = 0, no_heading = 0, excluded_pitch = 0;
  // The expected heading σ per row, from the calibration's envelope (tilt rings
  // and the per-sample terms), where the params file holds them.
  const std::optional<EnvelopeDoc>& env = doc.envelope;
  const bool have_sigma = env && env->per_sample_heading_sigma_deg >= 0 && !env->tilt_deg.empty();
  double sum_z2 = 0, sum_sigma2 = 0;
  long n_sigma = 0, beyond_envelope = 0;
  {
    AtomicOutputFile trace(o.output);
    std::ostream& out = trace.stream();
    out << heading_trace_header() << "\n";
    LogSampleReader reader(o.input, o.log, model, model_opts, true, o.reader_thread);
    reader.set_time_offset(time_offset_s);
    LogSample ls;
    // Rows are formatted with append_fixed (= printf "%.6f"/"%.4f", faster) and
    // written in blocks of about 64 kB.
    std::string block;
    block.reserve(70000);
    auto num = [&block](double v, int precision) {
      append_fixed(block, v, precision);
      block += ',';
    };
    auto end_row = [&block, &out](const char* tail) {
      block += tail;
      if (block.size() >= 65536) {
        out.write(block.data(), static_cast<std::streamsize>(block.size()));
        block.clear();
      }
    };
    UnitCheck<double> units;
    while (reader.next(ls)) {
      ++rows;
      const Sample<double>& s = ls.sample;
      units.add(s);
      const double D = deg_to_rad(ls.declination_deg);
      const EulerAngles<double> e = euler_from_quaternion(s.q_nb);  // for the pitch and roll columns
      const double pitch_deg = rad_to_deg(e.pitch_rad);
      const double roll_deg = rad_to_deg(e.roll_rad);
      const Eigen::Vector3d h_cal = cal.apply(s.mag_raw_uT);
      const HeadingComparison<double> c = compare_heading(h_cal, s.mag_raw_uT, s.q_nb, D);
      // Tilt: the body z axis from down (cos = cos pitch · cos roll); the expected σ and the envelope there.
      const double tilt_deg = rad_to_deg(std::acos(std::clamp(std::cos(e.pitch_rad) * std::cos(e.roll_rad), -1.0, 1.0)));
      const double sigma_deg = have_sigma ? env->expected_sigma_at(tilt_deg) : -1.0;
      const bool in_envelope = env && tilt_deg <= env->trusted_tilt_deg + 1e-9;
      const auto tail = [&](bool in_stats) {
        block += in_stats ? "1," : "0,";
        num(tilt_deg, 4);
        if (sigma_deg >= 0) num(sigma_deg, 4);
        else block += ',';
        end_row(!env ? "\n" : in_envelope ? "1\n" : "0\n");
      };
      if (!s.has_reference_heading) {
        // Only the tilt is a reference: the magnetometer headings, no error.
        ++no_heading;
        if (plot_data) plot_data->add_tilt_only(s.time_s, c);
        num(s.time_s, 6);
        block += ',';
        num(rad_to_deg(c.raw_rad), 4);
        num(rad_to_deg(c.calibrated_rad), 4);
        block += ",,";
        num(pitch_deg, 4);
        num(roll_deg, 4);
        tail(false);
        continue;
      }
      const double ref_deg = wrap_360_deg(rad_to_deg(c.reference_rad));
      const double err_deg = rad_to_deg(c.calibrated_error_rad);
      const double raw_err_deg = rad_to_deg(c.raw_error_rad);
      const double mag_deg = rad_to_deg(c.calibrated_rad);
      const double raw_deg = rad_to_deg(c.raw_rad);
      const bool counted = !o.max_abs_pitch_deg || std::abs(pitch_deg) <= *o.max_abs_pitch_deg;
      if (counted) {
        cal_stats.add(err_deg);
        raw_stats.add(raw_err_deg);
        if (sigma_deg > 0 && std::isfinite(err_deg)) {
          sum_z2 += (err_deg / sigma_deg) * (err_deg / sigma_deg);
          sum_sigma2 += sigma_deg * sigma_deg;
          ++n_sigma;
        }
        if (env && !in_envelope) ++beyond_envelope;
      } else {
        ++excluded_pitch;
      }
      if (plot_data) plot_data->add(s.time_s, c, !counted);
      num(s.time_s, 6);
      num(ref_deg, 4);
      num(raw_deg, 4);
      num(mag_deg, 4);
      num(err_deg, 4);
      num(raw_err_deg, 4);
      num(pitch_deg, 4);
      num(roll_deg, 4);
      tail(counted);
    }
    out.write(block.data(), static_cast<std::streamsize>(block.size()));
    shifted_dropped = reader.time_offset_dropped();
    apply_unit_check(o.input, units, o.log);  // before any output is committed
    std::unique_ptr<AtomicOutputFile> plot;
    if (plot_data) {
      const std::string excluded =
          o.max_abs_pitch_deg ? "|pitch| > " + fixed_deg(*o.max_abs_pitch_deg) + "° (not in the statistics)" : "";
      (plot = std::make_unique<AtomicOutputFile>(o.plot))
          ->write(plot_data->render("magcal heading: fit " + doc.fit,
                                    o.input + " (" + std::to_string(reader.summary().records) + " records)", excluded));
    }
    if (o.summary.empty()) {
      trace.commit();
    } else {
      nlohmann::ordered_json j;
      j["input"] = o.input;
      j["params"] = o.params;
      j["fit"] = doc.fit;
      j["rows"] = rows;
      j["rows_without_heading"] = no_heading;
      j["rows_excluded_pitch"] = excluded_pitch;
      if (o.max_abs_pitch_deg) j["max_abs_pitch_deg"] = *o.max_abs_pitch_deg;
      if (time_offset_s != 0) {
        j["time_offset_applied_s"] = time_offset_s;
        j["rows_dropped_time_offset"] = shifted_dropped;
      }
      j["p95_resolution_deg"] = HeadingErrorHistogram::fine_width_deg;
      j["calibrated"] = stats_json(cal_stats);
      j["raw"] = stats_json(raw_stats);
      if (n_sigma > 0) {
        nlohmann::ordered_json e;
        e["rows"] = n_sigma;
        e["sigma_rms_deg"] = std::sqrt(sum_sigma2 / double(n_sigma));
        e["normalized_error_rms"] = std::sqrt(sum_z2 / double(n_sigma));
        j["expected_sigma"] = e;
      }
      if (env) {
        j["trusted_tilt_deg"] = env->trusted_tilt_deg;
        j["rows_beyond_trusted_tilt"] = beyond_envelope;
      }
      AtomicOutputFile summary(o.summary);
      summary.write(j.dump(2) + "\n");
      trace.commit();
      summary.commit();
    }
    if (plot) plot->commit();
  }
  progress.bar().finish();
  if (o.quiet) return;
  std::ostream& out = report;
  out << "magcal heading: " << o.input << ": " << rows << " rows, " << cal_stats.count() << " in the statistics";
  if (no_heading) out << ", " << no_heading << " without reference heading";
  if (excluded_pitch) out << ", " << excluded_pitch << " with |pitch| > " << *o.max_abs_pitch_deg << "°";
  out << "\n";
  if (time_offset_s != 0) {
    char ms[32];
    std::snprintf(ms, sizeof ms, "%+.1f ms", 1000 * time_offset_s);
    out << "time offset " << ms << " applied" << (o.time_offset_s ? "" : " (the calibration's)") << ": "
        << shifted_dropped << " rows without a bracketing attitude dropped\n";
  }
  out << "heading error (deg) vs reference, fit " << doc.fit << ":\n";
  out << "              mean|e|      RMS      p95      max\n";
  print_stats(out, "calibrated", cal_stats);
  print_stats(out, "raw", raw_stats);
  if (n_sigma > 0) {
    char line[320];
    std::snprintf(line, sizeof line,
                  "expected heading sigma per row (the calibration's envelope at the row's tilt with the per-sample "
                  "terms of its calibration data): RMS %.2f°; error / sigma RMS %.2f (about 1 when this log's "
                  "errors are like the calibration data's)\n",
                  std::sqrt(sum_sigma2 / double(n_sigma)), std::sqrt(sum_z2 / double(n_sigma)));
    out << line;
  }
  if (env && beyond_envelope > 0)
    out << beyond_envelope << " of " << cal_stats.count() << " rows beyond the tilt the calibration is trusted to ("
        << (env->trusted_tilt_deg < 0 ? std::string("not even level") : fixed_deg(env->trusted_tilt_deg) + "°")
        << "; in_envelope = 0 in the trace)\n";
  if (o.output != "-") out << "wrote " << o.output << (o.summary.empty() ? "" : " and " + o.summary) << "\n";
  if (!o.plot.empty()) out << "wrote plot: " << o.plot << "\n";
}

}  // namespace magcal::cli
