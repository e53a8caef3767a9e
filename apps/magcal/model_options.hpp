#pragma once
// The model options shared by every subcommand that needs the earth's field
// (field, calibrate, simulate, monitor): which model, where to look, and
// whether to allow evaluation outside the model's validity.
#include <magcal/reference_field.hpp>

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace magcal::cli {

struct ModelOptions {
  std::string model{"wmm2025"};         ///< a name (wmm2025, igrf14) or a path to a .wmm file
  std::vector<std::string> model_dirs;  ///< --model-dir, searched before the defaults
  bool allow_extrapolation{false};      ///< outside the validity: warn instead of fail
};

/// Declares --model NAME|PATH, --model-dir DIR (repeatable) and --allow-extrapolation.
void add_model_options(CLI::App& app, ModelOptions& options);

/// The directories searched, in order: --model-dir entries, then default_model_dirs().
std::vector<std::string> model_search_dirs(const ModelOptions& options);

/// Loads the model named in @p options from model_search_dirs().
/// @throws CliError(exit_model, ...) with the ReferenceFieldError's message
///   (model name and every directory searched).
ReferenceField load_model(const ModelOptions& options);

/// Empty if (decimal_year, height_m) is inside the model's validity, otherwise a
/// sentence saying what is outside and the valid range, e.g. "date 2031.000 is
/// outside the validity of model wmm2025 (2025.0 to 2030.0)".
std::string validity_problem(const ReferenceField& field, double decimal_year, double height_m);

/// True exactly when validity_problem() is empty; allocates nothing, so a reader
/// can test every row and build its message (e.g. the FILE:LINE:COLUMN) only
/// for a point outside.
inline bool within_validity(const ReferenceField& field, double decimal_year, double height_m) {
  return field.time_in_range(decimal_year) && field.height_in_range(height_m);
}

/// Enforces the validity: returns true (the caller should warn) if a point is
/// outside but --allow-extrapolation was given; false if it is inside.
/// @param where prefix for the message, e.g. "points.csv:3: " (may be empty)
/// @throws CliError(exit_model, where + problem + hint) if outside and not allowed.
bool check_validity(const ReferenceField& field, const ModelOptions& options, double decimal_year,
                    double height_m, const std::string& where = "");

}  // namespace magcal::cli
