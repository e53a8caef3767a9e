#pragma once
// The CLI's subcommands, registered in one place for main() and the tests.
#include <CLI/CLI.hpp>

namespace magcal::cli {

/// Registers every subcommand (one setup_x per cmd_x.hpp) on `app`, then the
/// "Examples:" footers of their --help (help_examples.hpp).
void setup_commands(CLI::App& app);

}  // namespace magcal::cli
