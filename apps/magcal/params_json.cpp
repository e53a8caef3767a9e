#include "params_json.hpp"

#include "errors.hpp"

namespace magcal::cli {

void require_passed(const ParamsDoc& doc, const std::string& path, bool force) {
  if (doc.passed || force) return;
  std::string failed;
  for (const CheckDoc& c : doc.checks)
    if (!c.passed) failed += (failed.empty() ? "" : ", ") + c.name;
  throw InputError(path, 0, 0,
                   "this calibration failed its quality checks (\"passed\": false" +
                       (failed.empty() ? std::string() : "; failed: " + failed) +
                       "), so its headings cannot be trusted; recalibrate, or use --force to apply it anyway");
}

int exit_code_of(const ParamsError& e) {
  switch (e.kind()) {
    case ParamsError::Kind::invalid_input: return exit_input;
    case ParamsError::Kind::write_failed: return exit_io;
    case ParamsError::Kind::not_finite: return exit_internal;
  }
  return exit_internal;
}

std::string message_of(const ParamsError& e) {
  return e.kind() == ParamsError::Kind::invalid_input ? e.located() : std::string(e.what());
}

}  // namespace magcal::cli
