// libFuzzer target: arbitrary bytes as a CSV log through CsvReader and LogReader.
// Expected outcomes are InputError/CliError; anything else (a crash, UB, a leak,
// another exception, a hang) is a bug, and so is any of these properties failing:
//  - every number() either throws InputError or returns a finite value;
//  - a LogRecord holds only finite values, a unit quaternion, latitude in
//    [-90, 90], longitude in [-360, 360], and time_s that does not decrease;
//  - the outcome (rows, fields, columns, records, warnings, the error message)
//    does not depend on the read chunk size (16 bytes vs the default 64 KiB).
#include "csv_reader.hpp"
#include "errors.hpp"
#include "fuzz_common.hpp"
#include "log_reader.hpp"

#include <cmath>
#include <cstdint>
#include <string>

using namespace magcal::cli;
using magcal::fuzz::die;
using magcal::fuzz::MemFile;

namespace {

std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

/// Everything CsvReader reports about the file, as text.
std::string csv_transcript(const std::string& path, std::size_t chunk) {
  std::string t;
  try {
    CsvReader csv(path, ',', chunk, "in.csv");
    t += "header@" + std::to_string(csv.header_line()) + ":";
    for (std::size_t i = 0; i < csv.header().size(); ++i)
      t += "[" + csv.header()[i] + "@" + std::to_string(csv.header_column(i)) + "]";
    t += "\n";
    while (csv.next_row()) {
      if (csv.field_count() != csv.header().size()) die("row field count differs from the header");
      t += std::to_string(csv.line()) + ":";
      for (std::size_t i = 0; i < csv.field_count(); ++i) {
        // column(i) costs O(line length): record it for the first fields only.
        t += "[" + std::string(csv.field(i)) + "@" + (i < 64 ? std::to_string(csv.column(i)) : "") + "=";
        try {
          const double v = csv.number(i, "c");
          if (!std::isfinite(v)) die("CsvReader::number returned a non-finite value");
          t += num(v);
        } catch (const InputError& e) {
          t += "E:" + e.located();
        }
        t += "]";
      }
      t += "\n";
    }
    t += "rows " + std::to_string(csv.rows()) + "\n";
  } catch (const InputError& e) {
    t += "error: " + e.located() + "\n";
  } catch (const CliError& e) {
    t += "cli error: " + std::string(e.what()) + "\n";
  }
  return t;
}

void check_finite(double v, const char* what) {
  if (!std::isfinite(v)) die(std::string("LogRecord.") + what + " is not finite");
}

/// Everything LogReader reports, as text, checking each record's properties.
std::string log_transcript(const std::string& path, const LogOptions& opts, std::size_t chunk) {
  std::string t;
  try {
    LogReader log(path, opts,
                  [&t](const std::string& file, long line, const std::string& what) {
                    t += "warning " + file + ":" + std::to_string(line) + ": " + what + "\n";
                  },
                  chunk);
    LogRecord r;
    bool have_prev = false;
    double prev_time = 0.0;
    while (log.next(r)) {
      check_finite(r.time_s, "time_s");
      for (int i = 0; i < 3; ++i) check_finite(r.mag_uT[i], "mag_uT");
      check_finite(r.q_nb.w(), "q_nb");
      check_finite(r.q_nb.x(), "q_nb");
      check_finite(r.q_nb.y(), "q_nb");
      check_finite(r.q_nb.z(), "q_nb");
      if (std::abs(r.q_nb.norm() - 1.0) > 1e-9) die("LogRecord.q_nb is not a unit quaternion");
      check_finite(r.lat_deg, "lat_deg");
      check_finite(r.lon_deg, "lon_deg");
      check_finite(r.alt_m, "alt_m");
      check_finite(r.decimal_year, "decimal_year");
      if (r.lat_deg < -90.0 || r.lat_deg > 90.0) die("LogRecord.lat_deg out of [-90, 90]");
      if (r.lon_deg < -360.0 || r.lon_deg > 360.0) die("LogRecord.lon_deg out of [-360, 360]");
      if (have_prev && r.time_s < prev_time) die("LogRecord.time_s decreased");
      have_prev = true;
      prev_time = r.time_s;
      t += std::to_string(r.line) + ": " + num(r.time_s) + " " + num(r.mag_uT.x()) + " " +
           num(r.mag_uT.y()) + " " + num(r.mag_uT.z()) + " " + num(r.q_nb.w()) + " " +
           num(r.q_nb.x()) + " " + num(r.q_nb.y()) + " " + num(r.q_nb.z()) + " " +
           (r.has_heading ? "h " : "- ") + num(r.lat_deg) + " " + num(r.lon_deg) + " " +
           num(r.alt_m) + " " + num(r.decimal_year) + "\n";
    }
    if (log.summary().records < 1) die("LogReader returned no record after a successful open");
  } catch (const InputError& e) {
    t += "error: " + e.located() + "\n";
  } catch (const CliError& e) {
    t += "cli error: " + std::string(e.what()) + "\n";
  }
  return t;
}

void same(const std::string& a, const std::string& b, const char* what) {
  if (a != b) die(std::string(what) + " depends on the chunk size:\n--- 64 KiB:\n" + a +
                  "--- 16 bytes:\n" + b);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const MemFile file(data, size);
  same(csv_transcript(file.path(), csv_default_chunk_bytes), csv_transcript(file.path(), 16),
       "CsvReader");

  const LogOptions defaults;
  same(log_transcript(file.path(), defaults, csv_default_chunk_bytes),
       log_transcript(file.path(), defaults, 16), "LogReader (default options)");

  // A second option set reaches the unit conversion and the reference-free path.
  LogOptions other;
  other.mag_unit = MagUnit::G;
  other.require_attitude = false;
  log_transcript(file.path(), other, csv_default_chunk_bytes);
  return 0;
}
