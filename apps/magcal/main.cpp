// magcal command-line tool: registers the subcommands and maps every error to
// a message and an exit code, in this one place.
#include "commands.hpp"
#include "errors.hpp"
#include "params_json.hpp"

#include <magcal/version.hpp>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <iostream>

int main(int argc, char** argv) {
  using namespace magcal::cli;
  CLI::App app{"magcal: fast magnetometer calibration with little space coverage\n"
               "(Wahdan et al.): reference-aided per-axis and soft-iron calibration, heading,\n"
               "earth-field models (WMM2025, IGRF-14)."};
  app.set_version_flag("--version", std::string("magcal ") + MAGCAL_VERSION);
  app.require_subcommand(1);
  setup_commands(app);  // every subcommand, their --version, the deferred file checks (commands.cpp)

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version (CLI11's "success" errors): its own output, to stdout.
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    std::cerr << "magcal: error: " << parse_error_message(app, e) << "\n" << parse_error_hint(app) << "\n";
    return exit_usage;
  } catch (const InputError& e) {
    std::cerr << "magcal: error: " << e.located() << "\n";
    return exit_input;
  } catch (const CliError& e) {
    std::cerr << "magcal: error: " << e.what() << "\n";
    return e.exit_code;
  } catch (const magcal::ParamsError& e) {
    std::cerr << "magcal: error: " << message_of(e) << "\n";
    return exit_code_of(e);
  } catch (const std::exception& e) {
    std::cerr << "magcal: internal error: " << e.what() << "\n";
    return exit_internal;
  }
  return exit_ok;
}
