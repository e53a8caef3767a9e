#pragma once
// The model options shared by every subcommand that needs the earth's field
// (field, calibrate, simulate, monitor, heading): which model, where to look, and
// whether to allow evaluation outside the model's validity.
//
// The default model is "auto": WMM2025 inside its validity (2025.0–2030.0),
// IGRF-14 outside it (1900.0–2030.0), decided on the date of the data (the first
// record of a log); the choice is said on stderr when it is not WMM2025. A name
// given with --model is used as given.
#include "cli_fwd.hpp"
#include "log_options.hpp"

#include <magcal/reference_field.hpp>

#include <string>
#include <vector>

namespace magcal::cli {

/// The value of --model that lets magcal choose by date (the default).
inline constexpr const char* auto_model = "auto";

struct ModelOptions {
  std::string model{auto_model};        ///< "auto", a name (wmm2025, igrf14) or a path to a .wmm file
  std::vector<std::string> model_dirs;  ///< --model-dir, searched before the defaults
  bool allow_extrapolation{false};      ///< outside the validity: warn instead of fail
};

/// The bundled models "auto" chooses among, in order of preference: wmm2025, igrf14.
const std::vector<std::string>& auto_model_names();

/// True when options.model is "auto" (no model named).
bool is_auto_model(const ModelOptions& options);

/// Declares --model auto|NAME|PATH, --model-dir DIR (repeatable) and --allow-extrapolation.
void add_model_options(CLI::App& app, ModelOptions& options);

/// The directories searched, in order: --model-dir entries, then default_model_dirs().
std::vector<std::string> model_search_dirs(const ModelOptions& options);

/// Loads the model named in @p options from model_search_dirs(); "auto" loads the
/// first of auto_model_names() (for callers without a date; prefer resolve_model()).
/// @throws CliError(exit_model, ...) with the ReferenceFieldError's message
///   (model name and every directory searched).
ReferenceField load_model(const ModelOptions& options);

/// The model for data dated @p decimal_year: the named model as load_model(); with
/// "auto", the first of auto_model_names() whose time validity covers the date, or,
/// if none does, the one whose validity ends nearest to it (check_validity() then
/// stops naming every model and its range, or warns with --allow-extrapolation).
/// @param what how the date is named in the note, e.g. "the log's date"
/// @param note set to e.g. "reference field: igrf14 (the log's date 2016.410 is
///   before wmm2025's 2025.0)" when "auto" chose another model than the first
///   because it covers the date, else cleared (may be null)
/// @throws CliError(exit_model) as load_model().
ReferenceField resolve_model(const ModelOptions& options, double decimal_year, const std::string& what,
                             std::string* note);

/// resolve_model() on the date of a log's first record: the --date constant, or
/// the first row read ahead from the file (a second, silent reader). Standard
/// input ('-') and other pipes cannot be read twice: there (and for a log whose
/// first row cannot be read, which the real pass then reports) "auto" takes the
/// first model, and a date it does not cover stops with the hint naming the model
/// that does (monitor, which reads stdin, chooses on its first record instead).
/// Prints the note on stderr ("magcal: reference field: ...") if @p announce.
/// @throws CliError(exit_model) as load_model().
ReferenceField load_model_for_log(const ModelOptions& options, const std::string& log_path,
                                  const LogOptions& log_options, bool announce);

/// The model options for applying a calibration made with @p recorded_model (its
/// params file's reference_field.model; empty if the file records none): that model
/// unless --model named one, so a calibration is applied with the model it was fitted
/// with. @throws CliError(exit_model) naming @p params_path if the recorded model
/// cannot be loaded (a path model that moved, a model directory not given).
ModelOptions with_recorded_model(const ModelOptions& options, const std::string& recorded_model,
                                 const std::string& params_path);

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
///   The hint names the bundled models that cover the point ("use --model igrf14");
///   if none does, every bundled model with its validity, and --allow-extrapolation.
bool check_validity(const ReferenceField& field, const ModelOptions& options, double decimal_year,
                    double height_m, const std::string& where = "");

}  // namespace magcal::cli
