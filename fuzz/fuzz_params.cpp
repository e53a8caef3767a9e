// libFuzzer target: arbitrary bytes as a params.json through params_from_json.
// Expected outcomes: a ParamsDoc, or ParamsError (invalid_input). Anything else (a crash, UB, a
// leak, another exception, a hang) is a bug, and so is any of these failing for
// an accepted document:
//  - its calibration (soft_iron, bias) and every other number are finite, so
//    params_to_json does not refuse it, and soft_iron is invertible;
//  - fit is a FitKind name and unit is "uT";
//  - writing it and reading it back gives the same document (same JSON text).
#include "fuzz_common.hpp"

#include <magcal/params_json.hpp>

#include <Eigen/LU>

#include <cstdint>
#include <string>

using namespace magcal;
using magcal::fuzz::die;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  ParamsDoc doc;
  try {
    doc = params_from_json(text, "params.json");
  } catch (const ParamsError& e) {
    if (e.file() != "params.json") die("ParamsError names another file: " + e.located());
    if (e.kind() != ParamsError::Kind::invalid_input) die("reading gave a write error: " + e.located());
    return 0;
  }
  const Calibration<double> cal = calibration_of(doc);
  if (!cal.soft_iron.allFinite() || !cal.bias_uT.allFinite()) die("accepted calibration is not finite");
  FitKind kind{};
  if (!parse_fit_kind(doc.fit.c_str(), kind)) die("accepted an unknown fit '" + doc.fit + "'");
  if (doc.unit != "uT") die("accepted unit '" + doc.unit + "'");
  const Eigen::Matrix3d inv = cal.soft_iron.inverse();
  if (!inv.allFinite()) die("accepted soft_iron has no finite inverse");
  if (cal.fit != kind) die("calibration_of changed the fit");

  std::string out;
  try {
    out = params_to_json(doc);  // throws ParamsError on any non-finite number
  } catch (const ParamsError& e) {
    die(std::string("accepted document cannot be written: ") + e.what());
  }
  ParamsDoc back;
  try {
    back = params_from_json(out, "written.json");
  } catch (const ParamsError& e) {
    die("written document is rejected on reading: " + e.located() + "\n" + out);
  }
  if (params_to_json(back) != out) die("write/read round trip changes the document:\n" + out);
  return 0;
}
