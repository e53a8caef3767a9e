#include "batch.hpp"

#include "errors.hpp"
#include "export_hint.hpp"
#include "params_json.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <system_error>
#include <thread>

namespace magcal::cli {

namespace fs = std::filesystem;

namespace {

int severity(int code) {
  switch (code) {
    case exit_ok: return 0;
    case exit_rejected: return 1;
    case exit_input: return 2;
    case exit_model: return 3;
    case exit_io: return 4;
    case exit_usage: return 5;
    default: return 6;  // exit_internal and anything unknown
  }
}

}  // namespace

bool is_batch(const std::vector<std::string>& inputs) {
  if (inputs.size() != 1) return inputs.size() > 1;
  std::error_code ec;
  return fs::is_directory(inputs[0], ec);
}

std::vector<BatchItem> expand_batch_inputs(const std::vector<std::string>& inputs) {
  std::vector<BatchItem> items;
  for (const std::string& in : inputs) {
    std::error_code ec;
    const fs::file_status st = fs::status(in, ec);
    if (ec || !fs::exists(st)) throw InputError(in, 0, 0, "no such file or directory");
    if (fs::is_directory(st)) {
      const std::string hint = px4_directory_hint(in);
      if (!hint.empty()) throw InputError(in, 0, 0, hint);
      std::vector<std::string> files;
      for (const fs::directory_entry& e : fs::directory_iterator(in, ec)) {
        std::error_code ec2;
        if (e.is_regular_file(ec2) && e.path().extension() == ".csv") files.push_back(e.path().string());
      }
      if (ec) throw CliError(exit_io, "cannot list directory " + in + ": " + ec.message());
      if (files.empty()) throw CliError(exit_usage, "directory " + in + " has no .csv files");
      std::sort(files.begin(), files.end());
      for (std::string& f : files) items.push_back({f, fs::path(f).stem().string()});
    } else {
      items.push_back({in, fs::path(in).stem().string()});
    }
  }
  std::map<std::string, std::string> seen;
  for (const BatchItem& it : items) {
    const auto r = seen.emplace(it.stem, it.input);
    if (!r.second)
      throw CliError(exit_usage, "inputs " + r.first->second + " and " + it.input + " have the same name '" +
                                     it.stem + "' and would write the same output; rename one or run them separately");
  }
  return items;
}

void prepare_output_dir(const std::string& dir, const std::string& option) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec))
      throw CliError(exit_usage, option + " " + dir +
                                     " is a file: with several inputs (or a directory) it must be an output "
                                     "directory, one output per input");
    return;
  }
  fs::create_directories(dir, ec);
  if (ec) throw CliError(exit_io, "cannot create output directory " + dir + ": " + ec.message());
}

std::string batch_output_path(const std::string& dir, const std::string& stem, const std::string& suffix) {
  return (fs::path(dir) / (stem + suffix)).string();
}

ErrorReport describe_current_exception(const std::string& input) {
  try {
    throw;
  } catch (const InputError& e) {
    return {exit_input, "magcal: error: " + e.located()};
  } catch (const CliError& e) {
    return {e.exit_code, "magcal: error: " + input + ": " + e.what()};
  } catch (const ParamsError& e) {
    const bool located = e.kind() == ParamsError::Kind::invalid_input;
    return {exit_code_of(e), "magcal: error: " + (located ? e.located() : input + ": " + e.what())};
  } catch (const std::exception& e) {
    return {exit_internal, "magcal: internal error: " + input + ": " + e.what()};
  } catch (...) {
    return {exit_internal, "magcal: internal error: " + input + ": unknown exception"};
  }
}

int worse_exit_code(int a, int b) { return severity(b) > severity(a) ? b : a; }

BatchOutcome run_batch(std::size_t items, int jobs, const std::function<void(std::size_t, std::ostream&)>& work,
              const std::function<std::string(std::size_t)>& input_name, std::ostream& report,
              std::ostream& errors) {
  struct Result {
    bool done{false};
    int code{exit_ok};
    std::string out, error;
  };
  std::vector<Result> results(items);
  std::mutex m;
  std::condition_variable cv;
  std::atomic<std::size_t> next{0};
  auto worker = [&]() {
    for (std::size_t i = next++; i < items; i = next++) {
      std::ostringstream out;
      Result r;
      try {
        work(i, out);
      } catch (...) {
        const ErrorReport e = describe_current_exception(input_name(i));
        r.code = e.exit_code;
        r.error = e.message;
      }
      r.out = out.str();
      r.done = true;
      {
        std::lock_guard<std::mutex> lock(m);
        results[i] = std::move(r);
      }
      cv.notify_one();
    }
  };
  const std::size_t n_threads = std::min<std::size_t>(items, static_cast<std::size_t>(std::max(jobs, 1)));
  std::vector<std::thread> threads;
  // With one job the work runs on this thread; otherwise this thread prints in order.
  if (n_threads > 1)
    for (std::size_t t = 0; t < n_threads; ++t) threads.emplace_back(worker);
  else
    worker();
  BatchOutcome outcome;
  for (std::size_t i = 0; i < items; ++i) {
    Result r;
    {
      std::unique_lock<std::mutex> lock(m);
      cv.wait(lock, [&] { return results[i].done; });
      r = std::move(results[i]);
    }
    report << r.out;
    report.flush();
    if (!r.error.empty()) errors << r.error << "\n";
    errors.flush();
    outcome.worst_exit_code = worse_exit_code(outcome.worst_exit_code, r.code);
    if (r.code != exit_ok) ++outcome.failed;
  }
  for (std::thread& t : threads) t.join();
  return outcome;
}

void run_batch_logs(const std::string& command, const std::vector<BatchItem>& items, int jobs,
                    const std::function<void(std::size_t, std::ostream&)>& work) {
  const BatchOutcome b =
      run_batch(items.size(), jobs, work, [&](std::size_t i) { return items[i].input; }, std::cout, std::cerr);
  if (b.failed > 0)
    throw CliError(b.worst_exit_code, command + ": " + std::to_string(b.failed) + " of " +
                                          std::to_string(items.size()) + " logs failed (see above)");
}

}  // namespace magcal::cli
