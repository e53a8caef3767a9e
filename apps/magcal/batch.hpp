#pragma once
// Many logs in one command: `magcal calibrate` / `magcal heading` with several
// inputs (files or directories) and --jobs N. Each log is independent, so they
// run on a pool of N threads; the reports are printed in input order, every
// failure is reported with its input's file name and stops nothing else.
//
// Naming rule (docs/batch.md): with one input file, -o is the output file as
// before. With several inputs or a directory, -o is an output DIRECTORY (created
// when missing) and input DIR/NAME.csv writes OUTDIR/NAME<suffix>, e.g.
// NAME.params.json (calibrate) or NAME.heading.csv (heading). Two inputs with the
// same stem, an input listed twice, or an output directory that is a file are
// usage errors found before anything runs.
//
// Exit code of a batch = the worst of its inputs, by severity
// internal (1) > usage (2) > io (6) > model (4) > input (3) > rejected (5) > ok (0).
#include <cstddef>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

namespace magcal::cli {

/// One input of a batch and where its output goes.
struct BatchItem {
  std::string input;   ///< the log
  std::string stem;    ///< file name without directory and last extension
};

/// Expands the command line's inputs: a directory becomes its regular files ending
/// in ".csv" (not recursive), sorted by name; a file stays as given.
/// @throws InputError for an input that does not exist, or a directory that
///   holds a PX4 ulog2csv export (the message names the `magcal import` command);
///   CliError(exit_usage) for an empty directory (no .csv files), or two inputs
///   with the same stem (they would write the same output), naming both.
std::vector<BatchItem> expand_batch_inputs(const std::vector<std::string>& inputs);

/// True if the inputs make a batch: more than one, or a directory.
bool is_batch(const std::vector<std::string>& inputs);

/// Makes `dir` usable as an output directory (created with parents when missing).
/// @param option the option's name for the message, e.g. "-o/--output"
/// @throws CliError(exit_usage) if it exists and is not a directory, CliError(exit_io)
///   if it cannot be created.
void prepare_output_dir(const std::string& dir, const std::string& option);

/// dir + "/" + stem + suffix.
std::string batch_output_path(const std::string& dir, const std::string& stem, const std::string& suffix);

/// The exit code and message main.cpp would print for the exception in flight
/// ("magcal: error: FILE:LINE:COLUMN: what" for InputError). For use in a catch block.
struct ErrorReport {
  int exit_code;
  std::string message;  ///< one line, no newline
};
ErrorReport describe_current_exception(const std::string& input);

/// The worse of two exit codes (see the file comment's order).
int worse_exit_code(int a, int b);

/// Runs `work(i, out)` for every item i on min(jobs, items) threads (jobs ≥ 1),
/// each writing its report to its own `out`; the reports are printed to `report`
/// in item order as they complete, each failure's message to `errors` as
/// "magcal: error: INPUT: ..." (InputError: "FILE:LINE:COLUMN: ..."). A failing
/// item does not stop the others.
/// @return the worst exit code (0 when all succeeded) and how many items failed.
struct BatchOutcome {
  int worst_exit_code{0};
  std::size_t failed{0};
};
BatchOutcome run_batch(std::size_t items, int jobs, const std::function<void(std::size_t, std::ostream&)>& work,
              const std::function<std::string(std::size_t)>& input_name, std::ostream& report,
              std::ostream& errors);

/// The batch of a subcommand: run_batch over `items` (reports to std::cout,
/// failures to std::cerr), then, if any log failed,
/// @throws CliError(worst exit code, "COMMAND: F of N logs failed (see above)").
void run_batch_logs(const std::string& command, const std::vector<BatchItem>& items, int jobs,
                    const std::function<void(std::size_t, std::ostream&)>& work);

}  // namespace magcal::cli
