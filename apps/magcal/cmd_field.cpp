#include "cmd_field.hpp"
#include "text.hpp"

#include "atomic_output.hpp"
#include "errors.hpp"
#include "fixed_format.hpp"
#include "progress.hpp"

#include <CLI/CLI.hpp>

#include <magcal/date.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>

namespace magcal::cli {

namespace {


std::string fixed(double x, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, x);
  return buf;
}

FieldValue evaluate_or_throw(const ReferenceField& field, double t, double lat, double lon, double h) {
  try {
    return field.evaluate(t, lat, lon, h);
  } catch (const ReferenceFieldError& e) {
    throw CliError(exit_usage, e.what());
  }
}

void print_text(std::ostream& o, const ReferenceField& f, double t, const FieldOptions& opt, const FieldValue& v) {
  o << "model " << f.name() << " (" << f.description() << "), valid " << fixed(f.min_year(), 1) << " to "
    << fixed(f.max_year(), 1) << ", " << fixed(f.min_height_m(), 0) << " to " << fixed(f.max_height_m(), 0)
    << " m\n";
  o << "at " << fixed(t, 6) << " (decimal year), lat " << shortest(opt.lat_deg) << " deg, lon "
    << shortest(opt.lon_deg) << " deg, " << shortest(opt.alt_m) << " m above the WGS84 ellipsoid\n";
  char line[256];
  std::snprintf(line, sizeof line, "%-10s %12s %12s %12s %12s %12s %11s %11s\n", "", "North(nT)", "East(nT)",
                "Down(nT)", "H(nT)", "F(nT)", "Decl(deg)", "Incl(deg)");
  o << line;
  std::snprintf(line, sizeof line, "%-10s %12.4f %12.4f %12.4f %12.4f %12.4f %11.6f %11.6f\n", "field",
                v.ned_nT.x(), v.ned_nT.y(), v.ned_nT.z(), v.horizontal_nT, v.total_nT, v.declination_deg,
                v.inclination_deg);
  o << line;
  std::snprintf(line, sizeof line, "%-10s %12.4f %12.4f %12.4f %12.4f %12.4f %11.6f %11.6f\n", "rate/yr",
                v.ned_rate_nT_per_year.x(), v.ned_rate_nT_per_year.y(), v.ned_rate_nT_per_year.z(),
                v.horizontal_rate_nT_per_year, v.total_rate_nT_per_year, v.declination_rate_deg_per_year,
                v.inclination_rate_deg_per_year);
  o << line;
}

void print_json(std::ostream& o, const ReferenceField& f, double t, const FieldOptions& opt, const FieldValue& v) {
  nlohmann::ordered_json j;
  j["model"] = f.name();
  j["description"] = f.description();
  j["decimal_year"] = t;
  j["lat_deg"] = opt.lat_deg;
  j["lon_deg"] = opt.lon_deg;
  j["alt_m"] = opt.alt_m;
  j["north_nT"] = v.ned_nT.x();
  j["east_nT"] = v.ned_nT.y();
  j["down_nT"] = v.ned_nT.z();
  j["horizontal_nT"] = v.horizontal_nT;
  j["total_nT"] = v.total_nT;
  j["declination_deg"] = v.declination_deg;
  j["inclination_deg"] = v.inclination_deg;
  j["north_rate_nT_per_year"] = v.ned_rate_nT_per_year.x();
  j["east_rate_nT_per_year"] = v.ned_rate_nT_per_year.y();
  j["down_rate_nT_per_year"] = v.ned_rate_nT_per_year.z();
  j["horizontal_rate_nT_per_year"] = v.horizontal_rate_nT_per_year;
  j["total_rate_nT_per_year"] = v.total_rate_nT_per_year;
  j["declination_rate_deg_per_year"] = v.declination_rate_deg_per_year;
  j["inclination_rate_deg_per_year"] = v.inclination_rate_deg_per_year;
  j["time_in_range"] = v.time_in_range;
  j["height_in_range"] = v.height_in_range;
  o << j.dump(2) << "\n";
}

/// "FILE:LINE:COLUMN: " of a validity problem at `p` (the date's column when the
/// date is outside the model's range, else the height's).
std::string validity_location(const std::string& file, const FieldPoint& p, const ReferenceField& field) {
  const long column = field.time_in_range(p.decimal_year) ? p.alt_column : p.date_column;
  return file + ":" + std::to_string(p.line) + ":" + std::to_string(column) + ": ";
}

/// Batch mode, streamed: one point read, evaluated and written at a time. To a
/// file the rows go to a temporary file renamed at the end; to standard output a
/// first pass checks every line (syntax, model validity) so that a bad file
/// prints nothing (for a regular file; a pipe is read once and streamed).
void run_batch(const FieldOptions& opt) {
  std::string note;
  FieldPoint p{};
  double first_year = NAN;  // the default model "auto" chooses on the first point's date
  if (is_auto_model(opt.model) && std::filesystem::is_regular_file(opt.input)) {  // a pipe is read once
    try {
      FieldPointReader ahead(opt.input);
      if (ahead.next(p)) first_year = p.decimal_year;
    } catch (const std::exception&) {
      // The real pass reads the same lines and reports the problem in its place.
    }
  }
  const ReferenceField field = resolve_model(opt.model, first_year, "the first point's date", &note);
  if (!note.empty()) std::cerr << "magcal: " << note << "\n";
  const bool to_stdout = opt.output.empty() || opt.output == "-";
  if (to_stdout && std::filesystem::is_regular_file(opt.input)) {
    FieldPointReader check(opt.input);
    while (check.next(p))
      if (!within_validity(field, p.decimal_year, p.alt_m))  // the location is built only here
        check_validity(field, opt.model, p.decimal_year, p.alt_m, validity_location(opt.input, p, field));
  }
  std::unique_ptr<AtomicOutputFile> file;
  if (!to_stdout) file = std::make_unique<AtomicOutputFile>(opt.output);
  std::ostream& out = to_stdout ? std::cout : file->stream();
  out << field_csv_header() << '\n';
  long outside = 0;
  std::string first_problem;
  FieldPointReader reader(opt.input);
  ProgressBar progress(progress_wanted(opt.quiet), "field", file_size_bytes(opt.input));
  std::uint64_t reported = 0;
  while (reader.next(p)) {
    progress.add(reader.bytes_read() - reported);
    reported = reader.bytes_read();
    if (!within_validity(field, p.decimal_year, p.alt_m)) {  // the location is built only here
      const std::string where = validity_location(opt.input, p, field);
      if (check_validity(field, opt.model, p.decimal_year, p.alt_m, where) && outside++ == 0)
        first_problem = where + validity_problem(field, p.decimal_year, p.alt_m);
    }
    const FieldValue v = evaluate_or_throw(field, p.decimal_year, p.lat_deg, p.lon_deg, p.alt_m);
    out << field_csv_row(p, v) << '\n';
  }
  progress.finish();
  if (outside > 0)
    std::cerr << "magcal: warning: " << outside << " point(s) outside the model's validity, extrapolated (first: "
              << first_problem << ")\n";
  if (file) {
    file->commit();
  } else {
    std::cout.flush();
    if (!std::cout) throw CliError(exit_io, "cannot write to standard output");
  }
}

}  // namespace

bool parse_date_or_decimal_year(const std::string& text, double& decimal_year_out) {
  if (parse_iso_date(text.data(), text.size(), decimal_year_out)) return true;
  // A bare 4-digit "2025" parses as a decimal year too; "2025-13-01" must not.
  if (text.find('-', 1) != std::string::npos) return false;
  return parse_finite(text, decimal_year_out);
}

FieldPointReader::FieldPointReader(const std::string& path) : path_(path), in_(path, std::ios::binary) {
  if (!in_) throw CliError(exit_io, "cannot open " + path);
}

bool FieldPointReader::next(FieldPoint& out) {
  static const char* const names[4] = {"decimal_year", "lat_deg", "lon_deg", "alt_m"};
  const std::string& line = line_;
  while (std::getline(in_, line_)) {
    ++line_no_;
    bytes_ += line_.size() + 1;
    if (!line_.empty() && line_.back() == '\r') line_.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    if (first_content_ && line.compare(first, 12, "decimal_year") == 0) {
      first_content_ = false;
      continue;
    }
    first_content_ = false;
    double values[4];
    long columns[4];
    std::size_t pos = 0;
    for (int k = 0; k < 4; ++k) {
      if (k > 0) {
        if (pos >= line.size())
          throw InputError(path_, line_no_, static_cast<long>(line.size() + 1),
                           std::string("expected 4 columns decimal_year,lat_deg,lon_deg,alt_m; missing ") + names[k]);
        ++pos;  // the comma
      }
      const std::size_t end = std::min(line.find(',', pos), line.size());
      std::size_t b = pos, e = end;
      while (b < e && (line[b] == ' ' || line[b] == '\t')) ++b;
      while (e > b && (line[e - 1] == ' ' || line[e - 1] == '\t')) --e;
      const std::string field = line.substr(b, e - b);
      columns[k] = static_cast<long>(b + 1);
      const bool ok = k == 0 ? parse_date_or_decimal_year(field, values[k]) : parse_finite(field, values[k]);
      if (!ok)
        throw InputError(path_, line_no_, columns[k],
                         std::string("expected ") + names[k] +
                             (k == 0 ? " (a decimal year or YYYY-MM-DD)" : " (a number)") + ", got '" + field + "'");
      if (k == 1 && !(values[1] >= -90.0 && values[1] <= 90.0))
        throw InputError(path_, line_no_, columns[k], "latitude " + field + " deg is outside [-90, 90]");
      pos = end;
    }
    if (pos < line.size())
      throw InputError(path_, line_no_, static_cast<long>(pos + 2),
                       "expected 4 columns decimal_year,lat_deg,lon_deg,alt_m; found more");
    out = FieldPoint{values[0], values[1], values[2], values[3], line_no_, columns[0], columns[3]};
    return true;
  }
  if (in_.bad()) throw CliError(exit_io, "cannot read " + path_);
  return false;
}

std::string field_csv_header() {
  return "decimal_year,lat_deg,lon_deg,alt_m,north_nT,east_nT,down_nT,horizontal_nT,total_nT,declination_deg,"
         "inclination_deg";
}

std::string field_csv_row(const FieldPoint& p, const FieldValue& v) {
  // The inputs shortest round-trip, the field "%.4f" and the angles "%.6f" (append_fixed
  // is printf's text without printf, which was about half of `magcal field`'s CPU).
  std::string row;
  row.reserve(160);
  for (const double x : {p.decimal_year, p.lat_deg, p.lon_deg, p.alt_m}) {
    char buf[32];
    row.append(buf, std::to_chars(buf, buf + sizeof buf, x).ptr);
    row += ',';
  }
  for (const double x : {v.ned_nT.x(), v.ned_nT.y(), v.ned_nT.z(), v.horizontal_nT, v.total_nT}) {
    append_fixed(row, x, 4);
    row += ',';
  }
  append_fixed(row, v.declination_deg, 6);
  row += ',';
  append_fixed(row, v.inclination_deg, 6);
  return row;
}

void setup_field(CLI::App& app) {
  auto opt = std::make_shared<FieldOptions>();
  CLI::App* sub = app.add_subcommand(
      "field",
      "Print the model earth field (north, east, down, H, F, declination, inclination and their\n"
      "rates) at a point, or for every line of a CSV file (--input).");
  sub->add_option("--lat", opt->lat_deg, "geodetic latitude, deg (-90..90)");
  sub->add_option("--lon", opt->lon_deg, "longitude, deg east");
  sub->add_option("--alt", opt->alt_m, "height above the WGS84 ellipsoid, m (default 0)");
  sub->add_option("--date", opt->date, "date YYYY-MM-DD[THH:MM[:SS]] (UTC) or a decimal year");
  sub->add_option("--format", opt->format, "single-point output: text, json or csv")
      ->check(CLI::IsMember({"text", "json", "csv"}))
      ->capture_default_str();
  sub->add_option("--input", opt->input, "batch: CSV with decimal_year,lat_deg,lon_deg,alt_m per line")
      ->check(CLI::ExistingFile);
  sub->add_option("-o,--output", opt->output, "batch: output CSV (written atomically; default stdout)");
  sub->add_flag("-q,--quiet", opt->quiet, "batch: no progress bar on stderr");
  add_model_options(*sub, opt->model);
  sub->callback([opt, sub]() {
    FieldOptions o = *opt;
    o.have_lat = sub->count("--lat") > 0;
    o.have_lon = sub->count("--lon") > 0;
    if (!o.input.empty() && (o.have_lat || o.have_lon || sub->count("--date") || sub->count("--alt")))
      throw CliError(exit_usage, "--input cannot be combined with --lat/--lon/--alt/--date");
    run_field(o);
  });
}

void run_field(const FieldOptions& opt) {
  if (!opt.input.empty()) {
    run_batch(opt);
    return;
  }
  if (!opt.output.empty()) throw CliError(exit_usage, "-o/--output is for batch mode (--input)");
  if (!opt.have_lat || !opt.have_lon || opt.date.empty())
    throw CliError(exit_usage, "need --lat, --lon and --date (or --input FILE)");
  if (!(opt.lat_deg >= -90.0 && opt.lat_deg <= 90.0))
    throw CliError(exit_usage, "latitude " + shortest(opt.lat_deg) + " deg is outside [-90, 90]");
  double t = 0;
  if (!parse_date_or_decimal_year(opt.date, t))
    throw CliError(exit_usage, "bad date '" + opt.date + "': expected YYYY-MM-DD[THH:MM[:SS]] or a decimal year");
  std::string note;
  const ReferenceField field = resolve_model(opt.model, t, "the date", &note);
  if (!note.empty()) std::cerr << "magcal: " << note << "\n";
  if (check_validity(field, opt.model, t, opt.alt_m))
    std::cerr << "magcal: warning: " << validity_problem(field, t, opt.alt_m) << "; extrapolating\n";
  const FieldValue v = evaluate_or_throw(field, t, opt.lat_deg, opt.lon_deg, opt.alt_m);
  if (opt.format == "json") {
    print_json(std::cout, field, t, opt, v);
  } else if (opt.format == "csv") {
    const FieldPoint p{t, opt.lat_deg, opt.lon_deg, opt.alt_m, 0};
    std::cout << field_csv_header()
              << ",north_rate_nT_per_year,east_rate_nT_per_year,down_rate_nT_per_year,horizontal_rate_nT_per_year,"
                 "total_rate_nT_per_year,declination_rate_deg_per_year,inclination_rate_deg_per_year\n"
              << field_csv_row(p, v);
    char buf[256];
    std::snprintf(buf, sizeof buf, ",%.4f,%.4f,%.4f,%.4f,%.4f,%.6f,%.6f\n", v.ned_rate_nT_per_year.x(),
                  v.ned_rate_nT_per_year.y(), v.ned_rate_nT_per_year.z(), v.horizontal_rate_nT_per_year,
                  v.total_rate_nT_per_year, v.declination_rate_deg_per_year, v.inclination_rate_deg_per_year);
    std::cout << buf;
  } else {
    print_text(std::cout, field, t, opt, v);
  }
}

}  // namespace magcal::cli
