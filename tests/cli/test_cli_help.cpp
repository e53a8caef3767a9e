// --help of every subcommand has examples, and every option an example uses
// exists; --version prints the version.
#include "cli_support.hpp"
#include "commands.hpp"
#include "help_examples.hpp"

#include <magcal/version.hpp>

#include <CLI/CLI.hpp>
#include <catch2/catch.hpp>

#include <cctype>
#include <sstream>

using namespace magcal::cli;
using magcal::test::cli_subcommands;

TEST_CASE("help examples: 2 to 3 per subcommand, every option they use is declared", "[cli][help]") {
  CLI::App app;
  setup_commands(app);
  for (const char* name : cli_subcommands) {
    INFO(name);
    CLI::App* sub = app.get_subcommand(name);
    const std::vector<std::string>& ex = help_examples(name);
    CHECK(ex.size() >= 2);
    CHECK(ex.size() <= 3);
    CHECK(sub->get_footer().find("Examples:") != std::string::npos);
    for (const std::string& line : ex) {
      INFO(line);
      const std::size_t at = line.find(std::string("magcal ") + name + " ");
      REQUIRE(at != std::string::npos);
      std::istringstream words(line.substr(at + 8 + std::string(name).size()));
      std::string w;
      while (words >> w) {
        if (w == "|" ) break;
        if (w.size() < 2 || w[0] != '-' || std::isdigit(static_cast<unsigned char>(w[1])) || w[1] == '.')
          continue;  // an argument, or a negative number
        const std::string opt = w.substr(0, w.find('='));
        INFO(opt);
        CHECK(sub->get_option_no_throw(opt) != nullptr);
      }
    }
  }
}

#ifdef MAGCAL_CLI

TEST_CASE("magcal SUB --help: exit 0, usage and examples", "[cli][help]") {
  for (const char* name : cli_subcommands) {
    INFO(name);
    const magcal::test::CliRun r = magcal::test::run_cli(std::string(name) + " --help");
    CHECK(r.code == 0);
    CHECK(r.out.find("Examples:") != std::string::npos);
    CHECK(r.out.find(std::string("  magcal ") + name + " ") != std::string::npos);
    CHECK(r.err.empty());
  }
}

TEST_CASE("magcal --version prints the version", "[cli][help]") {
  const magcal::test::CliRun r = magcal::test::run_cli("--version");
  CHECK(r.code == 0);
  CHECK(r.out == std::string("magcal ") + MAGCAL_VERSION + "\n");
}

#endif
