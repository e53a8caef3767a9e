#pragma once
// Example command lines for every subcommand's --help (a CLI11 footer), kept in
// one place so that a test can check each example against the options the
// subcommand really declares.

#include "cli_fwd.hpp"

#include <string>
#include <vector>

namespace magcal::cli {

/// The example command lines of subcommand `name` (each starting with "magcal NAME"),
/// empty for an unknown name.
const std::vector<std::string>& help_examples(const std::string& name);

/// Sets the footer "Examples:\n  LINE\n..." of every subcommand of `app` that has
/// examples. Call after all setup_x(app).
void add_help_examples(CLI::App& app);

}  // namespace magcal::cli
