#include "model_options.hpp"

#include "data_dir.hpp"
#include "errors.hpp"

#include <cstdio>

namespace magcal::cli {

void add_model_options(CLI::App& app, ModelOptions& options) {
  app.add_option("--model", options.model,
                 "magnetic model: a name (wmm2025, igrf14) looked up in the model directories, or a "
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
  try {
    return ReferenceField::load(options.model, model_search_dirs(options));
  } catch (const ReferenceFieldError& e) {
    throw CliError(exit_model, e.what());
  }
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
  if (!options.allow_extrapolation)
    throw CliError(exit_model, where + problem + " (use --allow-extrapolation to evaluate anyway)");
  return true;
}

}  // namespace magcal::cli
