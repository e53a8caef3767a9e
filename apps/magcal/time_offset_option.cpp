#include "time_offset_option.hpp"

#include "errors.hpp"
#include "log_samples.hpp"
#include "text.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace magcal::cli {

namespace {

TimeOffsetEstimate<double> estimate_spool(SampleSpool& spool) {
  return estimate_time_offset<double>([&spool](auto&& visit) {
    spool.rewind();
    Sample<double> s;
    while (spool.next(s)) visit(s);
  });
}

std::string ms(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f ms", s * 1000.0);
  return b;
}

}  // namespace

double resolve_time_offset(const std::optional<double>& given, const ParamsDoc& doc, const std::string& params_path) {
  if (given) return *given;
  if (!doc.time_offset) return 0.0;
  const double v = doc.time_offset->applied_s;
  if (!(std::fabs(v) <= max_time_offset_s))
    throw CliError(exit_input, params_path + ": time_offset.applied_s " + std::to_string(v) + " s is outside [-" +
                                   std::to_string(int(max_time_offset_s)) + ", " + std::to_string(int(max_time_offset_s)) +
                                   "] s; pass --time-offset to override");
  return v;
}

void add_time_offset_option(CLI::App& sub, std::string& value) {
  sub.add_option("--time-offset", value,
                 "magnetometer-to-reference time offset: auto (estimate, apply when determined, re-fit) or "
                 "SECONDS (pair each reading at t with the attitude at t + SECONDS; negative: the magnetometer "
                 "lags); default: estimate and report only");
}

std::optional<double> parse_time_offset(const std::string& option) {
  if (option == "auto") return std::nullopt;
  double v = 0;
  if (!parse_finite(option, v) || std::fabs(v) > max_time_offset_s)
    throw CliError(exit_usage, "--time-offset: expected auto or a number of seconds in [-" +
                                   std::to_string(int(max_time_offset_s)) + ", " + std::to_string(int(max_time_offset_s)) +
                                   "], got '" + option + "'");
  return v;
}

TimeOffsetRun plan_time_offset(const std::string& option, const std::string& input, const LogOptions& log,
                               const ReferenceField& model, const ModelOptions& model_opts) {
  TimeOffsetRun run;
  if (option.empty()) return run;
  const std::optional<double> seconds = parse_time_offset(option);
  if (!seconds) {
    run.mode = "auto";
    SampleSpool spool(input);
    {
      LogSampleReader reader(input, log, model, model_opts, false, false);
      LogSample ls;
      while (reader.next(ls)) spool.add(ls.sample);
    }
    run.before = estimate_spool(spool);
    if (run.before->determined) run.applied_s = run.before->offset_s;
    return run;
  }
  run.mode = "given";
  run.applied_s = *seconds;
  return run;
}

void finish_time_offset(TimeOffsetRun& run, SampleSpool& spool) { run.after = estimate_spool(spool); }

TimeOffsetDoc time_offset_doc(const TimeOffsetRun& run) {
  TimeOffsetDoc d;
  d.mode = run.mode;
  d.applied_s = run.applied_s;
  d.rows_dropped = run.rows_dropped;
  const TimeOffsetEstimate<double>& e = run.after;
  d.estimated = e.ok();
  d.determined = e.determined;
  if (e.ok()) {
    d.estimated_s = run.applied_s + e.offset_s;
    d.stddev_s = e.stddev_s;
  }
  if (!e.ok() || !e.determined) d.note = e.reason;
  if (run.mode == "auto" && run.before && !run.before->determined)
    d.note = "not applied: " + run.before->reason;
  return d;
}

std::string time_offset_line(const TimeOffsetDoc& d) {
  if (!d.estimated) return "time offset: not estimated (" + d.note + ")";
  TimeOffsetEstimate<double> e;
  e.offset_s = d.estimated_s;
  e.stddev_s = d.stddev_s;
  std::string s = "time offset: " + describe_time_offset(e) + " (estimated";
  if (!d.determined) s += ", not determined: " + d.note;
  if (d.applied_s == 0.0) {
    s += "; not applied";
    const bool negligible = negligible_time_offset(d.estimated_s, d.stddev_s);
    if (d.mode == "estimate" && d.determined)
      s += negligible ? " (negligible)" : "; use --time-offset auto to correct";
    if (d.mode == "auto" && !d.note.empty() && d.determined) s += "; " + d.note;
  } else {
    s += "; applied " + ms(d.applied_s) + (d.mode == "auto" ? " (auto)" : "") + ", " +
         std::to_string(d.rows_dropped) + " rows without a bracketing attitude dropped";
  }
  return s + ")";
}

}  // namespace magcal::cli
