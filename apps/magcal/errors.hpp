#pragma once
// Error types and exit codes of the CLI. main.cpp maps them to messages and exit
// codes in exactly one place.
#include <stdexcept>
#include <string>

namespace magcal::cli {

/// Exit codes of the magcal command (documented in the README).
enum ExitCode : int {
  exit_ok = 0,
  exit_internal = 1,      ///< an unexpected failure (a bug)
  exit_usage = 2,         ///< bad command line
  exit_input = 3,         ///< bad input file (CSV, JSON): see the message's file:line:column
  exit_model = 4,         ///< magnetic model missing, corrupt, or outside its validity
  exit_rejected = 5,      ///< calibration computed but rejected by the quality checks
  exit_io = 6,            ///< output could not be written
};

/// Bad input at a known place: printed as "FILE:LINE:COLUMN: what".
/// line/column are 1-based; 0 means "not applicable" and is left out.
struct InputError : std::runtime_error {
  std::string file;
  long line{0};
  long column{0};
  InputError(std::string file_, long line_, long column_, const std::string& what)
      : std::runtime_error(what), file(std::move(file_)), line(line_), column(column_) {}
  /// "FILE:LINE:COLUMN: what" with the missing parts left out.
  std::string located() const {
    std::string s = file;
    if (line > 0) s += ":" + std::to_string(line);
    if (line > 0 && column > 0) s += ":" + std::to_string(column);
    return (s.empty() ? std::string() : s + ": ") + what();
  }
};

/// A failure with its own exit code and a plain message.
struct CliError : std::runtime_error {
  int exit_code;
  CliError(int code, const std::string& what) : std::runtime_error(what), exit_code(code) {}
};

}  // namespace magcal::cli
