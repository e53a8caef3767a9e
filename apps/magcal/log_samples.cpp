#include "log_samples.hpp"

#include "errors.hpp"

#include <iostream>

namespace magcal::cli {

LogSampleReader::LogSampleReader(const std::string& path, const LogOptions& log_opts, const ReferenceField& model,
                                 const ModelOptions& model_opts, bool warnings)
    : reader_(path, log_opts, warnings ? stderr_warnings() : LogWarningHandler()),
      field_(model),
      model_opts_(model_opts),
      model_(model),
      warned_(!warnings) {}

bool LogSampleReader::next(LogSample& out) {
  if (!reader_.next(out.record)) return false;
  const LogRecord& r = out.record;
  // The validity depends only on date and height: check when either changed.
  if (!have_last_ || r.decimal_year != last_year_ || r.alt_m != last_alt_) {
    const std::string where = reader_.file() + ":" + std::to_string(r.line) + ": ";
    if (check_validity(model_, model_opts_, r.decimal_year, r.alt_m, where) && !warned_) {
      std::cerr << "magcal: warning: " << where << validity_problem(model_, r.decimal_year, r.alt_m)
                << " (extrapolated: --allow-extrapolation)\n";
      warned_ = true;
    }
    have_last_ = true;
    last_year_ = r.decimal_year;
    last_alt_ = r.alt_m;
  }
  const FieldValue* v = nullptr;
  try {
    v = &field_.evaluate(r.decimal_year, r.lat_deg, r.lon_deg, r.alt_m);
  } catch (const ReferenceFieldError& e) {
    throw InputError(reader_.file(), r.line, 0, e.what());
  }
  Sample<double>& s = out.sample;
  s.time_s = r.time_s;
  s.mag_raw = r.mag_uT;
  s.q_nb = r.q_nb;
  s.field_ned = v->ned_nT * 1e-3;
  s.has_reference_heading = r.has_heading;
  out.declination_deg = v->declination_deg;
  return true;
}

}  // namespace magcal::cli
