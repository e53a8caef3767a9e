#pragma once
// The CLI's side of the calibration parameters file: the reading, validation and
// writing are the library's (<magcal/params_json.hpp>, component magcal::json);
// here only the CLI's policy (refuse a failed calibration unless --force) and the
// exit code of a ParamsError (main.cpp and batch.cpp map errors).
#include <magcal/params_json.hpp>

#include <string>

namespace magcal::cli {

/// Refuses to apply a calibration whose quality checks failed ("passed": false,
/// e.g. written by `calibrate --force`) unless @p force: heading and monitor.
/// @throws InputError(path, 0, 0, ...) naming the failed checks and --force.
void require_passed(const ParamsDoc& doc, const std::string& path, bool force);

/// The exit code of a params error: exit_input (a bad file), exit_io (a failed
/// write) or exit_internal (a NaN in a document being written: a bug).
int exit_code_of(const ParamsError& e);

/// The message of a params error: "FILE:LINE:COLUMN: what" for a bad file,
/// what() for the others (it names the file already, or there is none).
std::string message_of(const ParamsError& e);

}  // namespace magcal::cli
