#include "model_options.hpp"
#include "text.hpp"

#include "data_dir.hpp"
#include "errors.hpp"
#include "log_reader.hpp"

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>

namespace magcal::cli {

namespace {


/// Loads a bundled model by name, or nothing if it is not installed or broken
/// (only the models actually found are offered or named).
std::optional<ReferenceField> try_load(const std::string& name, const ModelOptions& options) {
  try {
    return ReferenceField::load(name, model_search_dirs(options));
  } catch (const ReferenceFieldError&) {
    return std::nullopt;
  }
}

/// Years between @p decimal_year and the model's time validity (0 inside).
double years_outside(const ReferenceField& f, double decimal_year) {
  if (decimal_year < f.min_year()) return f.min_year() - decimal_year;
  if (decimal_year > f.max_year()) return decimal_year - f.max_year();
  return 0.0;
}

}  // namespace

const std::vector<std::string>& auto_model_names() {
  static const std::vector<std::string> names{"wmm2025", "igrf14"};
  return names;
}

bool is_auto_model(const ModelOptions& options) { return options.model == auto_model; }

void add_model_options(CLI::App& app, ModelOptions& options) {
  app.add_option("--model", options.model,
                 "magnetic model: auto (WMM2025 inside its validity 2025.0-2030.0, IGRF-14 outside it, by the "
                 "date of the first record), a name (wmm2025, igrf14) looked up in the model directories, or a "
                 "path to a GeographicLib .wmm file")
      ->capture_default_str();
  app.add_option("--model-dir", options.model_dirs,
                 "directory with NAME.wmm files, searched before the default ones (repeatable)");
  app.add_flag("--allow-extrapolation", options.allow_extrapolation,
               "evaluate outside the model's validity (time, height) with a warning instead of an error");
}

std::vector<std::string> model_search_dirs(const ModelOptions& options) {
  std::vector<std::string> dirs = options.model_dirs;
  for (auto& d : default_model_dirs()) dirs.push_back(d);
  return dirs;
}

ReferenceField load_model(const ModelOptions& options) {
  const std::string& name = is_auto_model(options) ? auto_model_names().front() : options.model;
  try {
    return ReferenceField::load(name, model_search_dirs(options));
  } catch (const ReferenceFieldError& e) {
    throw CliError(exit_model, e.what());
  }
}

ReferenceField resolve_model(const ModelOptions& options, double decimal_year, const std::string& what,
                             std::string* note) {
  if (note) note->clear();
  if (!is_auto_model(options) || !std::isfinite(decimal_year)) return load_model(options);
  std::optional<ReferenceField> best, first;
  for (const std::string& name : auto_model_names()) {
    std::optional<ReferenceField> f = try_load(name, options);
    if (!f) continue;
    if (!first) first = f;
    if (!best || years_outside(*f, decimal_year) < years_outside(*best, decimal_year)) best = f;
    if (f->time_in_range(decimal_year)) break;
  }
  if (!best) return load_model(options);  // none installed: the error names the first one
  if (note && best->name() != first->name() && best->time_in_range(decimal_year)) {
    const bool before = decimal_year < first->min_year();
    *note = "reference field: " + best->name() + " (" + what + " " + fmt("%.3f", decimal_year) + " is " +
            (before ? "before " : "after ") + first->name() + "'s " +
            fmt("%.1f", before ? first->min_year() : first->max_year()) + ")";
  }
  return *best;
}

ReferenceField load_model_for_log(const ModelOptions& options, const std::string& log_path,
                                  const LogOptions& log_options, bool announce) {
  if (!is_auto_model(options)) return load_model(options);
  std::optional<double> year = log_options.decimal_year;
  std::error_code ec;
  if (!year && std::filesystem::is_regular_file(log_path, ec)) {  // a pipe cannot be read twice
    try {
      LogReader ahead(log_path, log_options, LogWarningHandler());
      LogRecord r;
      if (ahead.next(r)) year = r.decimal_year;
    } catch (const std::exception&) {
      // The real pass reads the same rows and reports the problem in its place.
    }
  }
  if (!year) return load_model(options);
  std::string note;
  ReferenceField f = resolve_model(options, *year, "the log's date", &note);
  if (announce && !note.empty()) std::cerr << "magcal: " << note << "\n";
  return f;
}

ModelOptions with_recorded_model(const ModelOptions& options, const std::string& recorded_model,
                                 const std::string& params_path) {
  if (!is_auto_model(options) || recorded_model.empty()) return options;
  ModelOptions o = options;
  o.model = recorded_model;
  try {
    (void)ReferenceField::load(o.model, model_search_dirs(o));
  } catch (const ReferenceFieldError& e) {
    throw CliError(exit_model, params_path + ": the calibration was made with model '" + recorded_model +
                                   "' (reference_field.model), which cannot be loaded: " + e.what() +
                                   "; give --model NAME|PATH");
  }
  return o;
}

std::string validity_problem(const ReferenceField& field, double decimal_year, double height_m) {
  char buf[256];
  std::string s;
  if (!field.time_in_range(decimal_year)) {
    std::snprintf(buf, sizeof buf, "date %.3f is outside the validity of model %s (%.1f to %.1f)", decimal_year,
                  field.name().c_str(), field.min_year(), field.max_year());
    s = buf;
  }
  if (!field.height_in_range(height_m)) {
    std::snprintf(buf, sizeof buf, "height %.1f m is outside the validity of model %s (%.0f to %.0f m above the WGS84 ellipsoid)",
                  height_m, field.name().c_str(), field.min_height_m(), field.max_height_m());
    s += (s.empty() ? "" : "; ") + std::string(buf);
  }
  return s;
}

bool check_validity(const ReferenceField& field, const ModelOptions& options, double decimal_year,
                    double height_m, const std::string& where) {
  const std::string problem = validity_problem(field, decimal_year, height_m);
  if (problem.empty()) return false;
  if (options.allow_extrapolation) return true;
  std::string hint = " (use --allow-extrapolation to evaluate anyway)";
  if (!field.time_in_range(decimal_year)) {
    // Another bundled model may cover the point: propose it, not extrapolation.
    std::string covering, ranges;
    for (const std::string& name : auto_model_names()) {
      const std::optional<ReferenceField> f = try_load(name, options);
      if (!f) continue;
      const std::string range = name + " " + fmt("%.1f", f->min_year()) + " to " + fmt("%.1f", f->max_year());
      ranges += (ranges.empty() ? "" : ", ") + range;
      if (covering.empty() && name != field.name() && within_validity(*f, decimal_year, height_m))
        covering = name;
    }
    if (!covering.empty())
      hint = " (model " + covering + " covers it: use --model " + covering + ")";
    else if (!ranges.empty())
      hint = " (no bundled model covers it: " + ranges + "; use --allow-extrapolation to evaluate anyway)";
  }
  throw CliError(exit_model, where + problem + hint);
}

}  // namespace magcal::cli
