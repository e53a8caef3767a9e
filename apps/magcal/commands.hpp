#pragma once
// The CLI's subcommands, registered in one place for main() and the tests.

#include "cli_fwd.hpp"

#include <string>

namespace magcal::cli {

/// Registers every subcommand (one setup_x per cmd_x.hpp) on `app`, then the
/// "Examples:" footers of their --help (help_examples.hpp), a --version flag on
/// every subcommand, and moves the existence checks of input files
/// (CLI::ExistingFile / ExistingPath / ExistingDirectory) to after the parse:
/// CLI11 runs validators before it reports unknown options, so `--fitt affine`
/// would say "Path does not exist: affine", and a missing file would be a usage
/// error (2). After the parse, a missing file throws InputError (exit 3).
void setup_commands(CLI::App& app);

/// The one-line message (no "magcal: error: " prefix, no newline) for a CLI11
/// parse error of `app`: an unknown option named as such ("unknown option
/// '--fitt' (did you mean '--fit'?)"), a stray argument ("unexpected argument
/// 'x'"), otherwise CLI11's own message.
std::string parse_error_message(const CLI::App& app, const CLI::ParseError& e);

/// "run 'magcal SUB --help' for its usage" for the subcommand the command line
/// selected ("run 'magcal --help' for the subcommands" when none).
std::string parse_error_hint(const CLI::App& app);

}  // namespace magcal::cli
