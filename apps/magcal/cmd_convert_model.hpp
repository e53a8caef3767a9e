#pragma once
// magcal convert-model: NOAA WMM .COF or IAGA .shc → GeographicLib NAME.wmm + NAME.wmm.cof.
#include "cli_fwd.hpp"
#include "model_convert.hpp"

#include <string>

namespace magcal::cli {

struct ConvertModelOptions {
  std::string input;        ///< .COF or .shc file
  std::string output;       ///< path of NAME.wmm (NAME.wmm.cof is written next to it)
  std::string format{"auto"};
  ConvertOptions convert;   ///< name defaults to the output's stem
};

/// Registers the convert-model subcommand.
void setup_convert_model(CLI::App& app);
/// Converts one file. @throws InputError, CliError.
void run_convert_model(const ConvertModelOptions& options);

}  // namespace magcal::cli
