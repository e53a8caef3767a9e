#pragma once
// Shared helpers for the tests that run the built `magcal` program: one way to
// run it and capture its exit code, stdout and stderr, and scratch files.
#include "test_support.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <regex>
#include <string>

namespace magcal::test {

/// What one run of the CLI gave: its exit code (-1 if it did not exit
/// normally, e.g. killed by a signal) and everything it printed.
struct CliRun {
  int code;
  std::string out, err;
};

/// The simulator's default site and date (Calgary, 2026-06-01) as magcal options.
inline const std::string calgary_site = "--lat 51.08 --lon -114.13 --alt 1100 --date 2026-06-01 ";

/// Every subcommand of magcal.
inline const char* const cli_subcommands[] = {"field", "convert-model", "simulate", "calibrate",
                                              "heading", "import", "monitor"};

/// An empty scratch directory tmp_dir()/name (removed and re-created).
inline std::filesystem::path fresh_dir(const std::string& name) {
  const std::filesystem::path d = tmp_dir() / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

/// The scratch directory tmp_dir()/name, created if needed (kept if present).
inline std::filesystem::path scratch_dir(const std::string& name) {
  const std::filesystem::path d = tmp_dir() / name;
  std::filesystem::create_directories(d);
  return d;
}

/// Runs `magcal ARGS` through the shell with stdout to the file OUT and stderr
/// to the file ERR (ARGS is pasted as is: quote paths with spaces yourself).
/// Returns the exit code, or -1 if it did not exit normally (e.g. a signal).
inline int run_cli(const std::string& args, const std::filesystem::path& out, const std::filesystem::path& err) {
  const std::string cmd =
      std::string("'") + MAGCAL_CLI + "' " + args + " >'" + out.string() + "' 2>'" + err.string() + "'";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// Runs `magcal ARGS` with stderr to the file ERR and stdout discarded.
inline int run_cli(const std::string& args, const std::filesystem::path& err) {
  return run_cli(args, "/dev/null", err);
}

/// Runs `magcal ARGS` and returns its exit code and everything it printed.
/// Safe when ctest runs test cases as parallel processes: the capture files
/// are per process and per call.
inline CliRun run_cli(const std::string& args) {
  static int calls = 0;
  const std::filesystem::path dir = tmp_dir() / "cli-capture";
  std::filesystem::create_directories(dir);
  const std::string tag = std::to_string(::getpid()) + "-" + std::to_string(++calls);
  const std::filesystem::path out = dir / ("stdout-" + tag), err = dir / ("stderr-" + tag);
  const int code = run_cli(args, out, err);
  CliRun r{code, slurp(out), slurp(err)};
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

/// True if TEXT contains "nan" (any case, optionally "-nan") as a word, not
/// inside a word such as "determinant".
inline bool has_nan(const std::string& text) {
  static const std::regex word("(^|[^A-Za-z])-?nan([^A-Za-z]|$)", std::regex::icase);
  return std::regex_search(text, word);
}

}  // namespace magcal::test
