#include "model_convert.hpp"
#include "text.hpp"

#include "atomic_output.hpp"
#include "errors.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace magcal::cli {

namespace {

struct Token {
  std::string text;
  long column;  // 1-based
};

std::vector<Token> split_ws(const std::string& line) {
  std::vector<Token> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    if (i >= line.size()) break;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    out.push_back({line.substr(start, i - start), static_cast<long>(start + 1)});
  }
  return out;
}

class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw CliError(exit_io, "cannot open " + path);
  }
  bool next(std::string& line) {
    if (!std::getline(in_, line)) return false;
    ++line_no_;
    return true;
  }
  long line_no() const { return line_no_; }
  [[noreturn]] void fail(long column, const std::string& what) const {
    throw InputError(path_, line_no_, column, what);
  }
  double number(const Token& t, const char* what) const {
    double v = 0;
    const char* b = t.text.data();
    const char* e = b + t.text.size();
    if (*b == '+') ++b;
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e || !std::isfinite(v))
      fail(t.column, std::string("expected ") + what + " (a number), got '" + t.text + "'");
    return v;
  }
  int integer(const Token& t, const char* what) const {
    int v = 0;
    const char* b = t.text.data();
    const char* e = b + t.text.size();
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e)
      fail(t.column, std::string("expected ") + what + " (an integer), got '" + t.text + "'");
    return v;
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::ifstream in_;
  long line_no_{0};
};

CoefficientSet empty_set(int degree) {
  CoefficientSet s;
  s.degree = degree;
  const std::size_t size = CoefficientSet::index(degree, degree) + 1;
  s.g.assign(size, 0.0);
  s.h.assign(size, 0.0);
  return s;
}

// Lowers the degree to the highest one with a non-zero coefficient.
void trim_degree(CoefficientSet& s) {
  int n = s.degree;
  for (; n > 0; --n) {
    bool nonzero = false;
    for (int m = 0; m <= n; ++m)
      nonzero = nonzero || s.g[CoefficientSet::index(n, m)] != 0.0 || s.h[CoefficientSet::index(n, m)] != 0.0;
    if (nonzero) break;
  }
  s.degree = n;
  s.g.resize(CoefficientSet::index(n, n) + 1);
  s.h.resize(CoefficientSet::index(n, n) + 1);
}

std::string base_name(const std::string& path) { return std::filesystem::path(path).filename().string(); }

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

ConvertedModel read_cof(const std::string& path, const ConvertOptions& opt) {
  Reader r(path);
  std::string line;
  ConvertedModel m;
  if (!r.next(line)) r.fail(0, "empty file; expected a WMM .COF header 'epoch name MM/DD/YYYY'");
  const auto head = split_ws(line);
  if (head.size() < 2) r.fail(1, "expected a WMM .COF header 'epoch name MM/DD/YYYY'");
  m.epoch = r.number(head[0], "the model epoch (decimal year)");
  const std::string cof_name = head[1].text;
  if (head.size() >= 3) {
    const std::string& d = head[2].text;
    int mo = 0, dd = 0, yy = 0;
    char tail = 0;
    if (std::sscanf(d.c_str(), "%2d/%2d/%4d%c", &mo, &dd, &yy, &tail) != 3 || mo < 1 || mo > 12 || dd < 1 || dd > 31)
      r.fail(head[2].column, "expected the release date as MM/DD/YYYY, got '" + d + "'");
    char buf[16];
    std::snprintf(buf, sizeof buf, "%04d-%02d-%02d", yy, mo, dd);
    m.release_date = buf;
  }
  struct Row { int n, m; double g, h, gd, hd; };
  std::vector<Row> rows;
  bool ended = false;
  int degree = 0;
  while (r.next(line)) {
    const auto t = split_ws(line);
    if (t.empty()) continue;
    if (t[0].text.rfind("9999", 0) == 0) { ended = true; break; }
    if (t.size() != 6)
      r.fail(t.size() < 6 ? 1 : t[6].column,
             "expected 6 fields 'n m g h gdot hdot', got " + std::to_string(t.size()));
    Row row{r.integer(t[0], "degree n"), r.integer(t[1], "order m"), r.number(t[2], "g (nT)"),
            r.number(t[3], "h (nT)"), r.number(t[4], "gdot (nT/yr)"), r.number(t[5], "hdot (nT/yr)")};
    if (row.n < 1 || row.n > 1000) r.fail(t[0].column, "degree n must be 1..1000, got " + t[0].text);
    if (row.m < 0 || row.m > row.n) r.fail(t[1].column, "order m must be 0..n, got " + t[1].text);
    if (row.m == 0 && (row.h != 0.0 || row.hd != 0.0)) r.fail(t[3].column, "h and hdot must be 0 for m = 0");
    degree = std::max(degree, row.n);
    rows.push_back(row);
  }
  if (!ended) r.fail(0, "truncated file: no end marker line of 9s");
  if (rows.empty()) r.fail(0, "no coefficient lines");
  CoefficientSet g = empty_set(degree), rate = empty_set(degree);
  std::vector<char> seen(g.g.size(), 0);
  for (const Row& row : rows) {
    const auto i = CoefficientSet::index(row.n, row.m);
    if (seen[i]) throw InputError(path, 0, 0, "coefficient n=" + std::to_string(row.n) + " m=" + std::to_string(row.m) + " given twice");
    seen[i] = 1;
    g.g[i] = row.g; g.h[i] = row.h; rate.g[i] = row.gd; rate.h[i] = row.hd;
  }
  seen[0] = 1;  // degree 0 is never given
  const auto missing = std::find(seen.begin(), seen.end(), 0);
  if (missing != seen.end()) {
    const int idx = static_cast<int>(missing - seen.begin());
    int n = 0;
    while (CoefficientSet::index(n + 1, 0) <= static_cast<std::size_t>(idx)) ++n;
    throw InputError(path, 0, 0, "coefficient n=" + std::to_string(n) + " m=" +
                                     std::to_string(idx - static_cast<int>(CoefficientSet::index(n, 0))) +
                                     " missing (degree " + std::to_string(degree) + " needs all)");
  }
  trim_degree(g);
  trim_degree(rate);
  m.models.push_back(std::move(g));
  m.rate = std::move(rate);
  m.delta_epoch = 5;
  m.min_time = m.epoch;
  m.max_time = m.epoch + 5;  // WMM models are valid for 5 years from the epoch
  m.min_height_m = opt.min_height_m.value_or(-1000.0);
  m.max_height_m = opt.max_height_m.value_or(850000.0);
  m.description = "World Magnetic Model " + cof_name;
  m.url = "https://www.ncei.noaa.gov/products/world-magnetic-model";
  m.publisher = "NOAA National Centers for Environmental Information and British Geological Survey";
  m.source_format = "NOAA COF";
  return m;
}

ConvertedModel read_shc(const std::string& path, const ConvertOptions& opt) {
  Reader r(path);
  std::string line;
  ConvertedModel m;
  std::vector<std::string> comments;
  std::vector<Token> t;
  for (;;) {
    if (!r.next(line)) r.fail(0, "truncated file: no parameter line 'nmin nmax ntimes order nsteps tstart tend'");
    if (!line.empty() && line[0] == '#') {
      std::string c = line.substr(1);
      c.erase(0, c.find_first_not_of(" \t"));
      while (!c.empty() && (c.back() == '\r' || c.back() == ' ')) c.pop_back();
      comments.push_back(c);
      continue;
    }
    t = split_ws(line);
    if (!t.empty()) break;
  }
  if (t.size() < 7) r.fail(1, "expected the parameter line 'nmin nmax ntimes order nsteps tstart tend'");
  const int nmin = r.integer(t[0], "nmin"), nmax = r.integer(t[1], "nmax"), ntimes = r.integer(t[2], "ntimes"),
            order = r.integer(t[3], "spline order");
  const double tstart = r.number(t[5], "start time"), tend = r.number(t[6], "end time");
  if (nmin != 1) r.fail(t[0].column, "only nmin = 1 is supported");
  if (nmax < 1 || nmax > 1000) r.fail(t[1].column, "nmax must be 1..1000");
  if (ntimes < 2) r.fail(t[2].column, "need at least 2 time columns");
  if (order != 2) r.fail(t[3].column, "only spline order 2 (piecewise linear) is supported");
  std::vector<double> times;
  while (times.empty()) {
    if (!r.next(line)) r.fail(0, "truncated file: no line of time columns");
    for (const Token& tok : split_ws(line)) times.push_back(r.number(tok, "a time column (decimal year)"));
  }
  if (static_cast<int>(times.size()) != ntimes)
    r.fail(1, "expected " + std::to_string(ntimes) + " time columns, got " + std::to_string(times.size()));
  const double dt = times[1] - times[0];
  for (int i = 1; i < ntimes; ++i) {
    const double step = times[i] - times[i - 1];
    if (!(step > 0)) r.fail(1, "time columns must increase");
    if (i < ntimes - 1 && std::fabs(step - dt) > 1e-9)
      r.fail(1, "time columns before the last must be equally spaced (GeographicLib's DeltaEpoch)");
  }
  std::vector<CoefficientSet> cols(static_cast<std::size_t>(ntimes), empty_set(nmax));
  std::vector<char> seen_g(cols[0].g.size(), 0), seen_h(cols[0].g.size(), 0);
  long rows = 0;
  while (r.next(line)) {
    if (!line.empty() && line[0] == '#') continue;
    t = split_ws(line);
    if (t.empty()) continue;
    if (static_cast<int>(t.size()) != ntimes + 2)
      r.fail(t.size() < static_cast<std::size_t>(ntimes + 2) ? 1 : t[static_cast<std::size_t>(ntimes + 2)].column,
             "expected " + std::to_string(ntimes + 2) + " fields 'n m v_1 .. v_" + std::to_string(ntimes) +
                 "', got " + std::to_string(t.size()));
    const int n = r.integer(t[0], "degree n"), mm = r.integer(t[1], "order m");
    if (n < nmin || n > nmax) r.fail(t[0].column, "degree n outside nmin..nmax: " + t[0].text);
    if (mm < -n || mm > n) r.fail(t[1].column, "order m must be -n..n, got " + t[1].text);
    const auto idx = CoefficientSet::index(n, std::abs(mm));
    auto& seen = mm >= 0 ? seen_g : seen_h;
    if (seen[idx]) r.fail(t[0].column, "coefficient n=" + t[0].text + " m=" + t[1].text + " given twice");
    seen[idx] = 1;
    for (int k = 0; k < ntimes; ++k) {
      const double v = r.number(t[static_cast<std::size_t>(k + 2)], "a coefficient (nT)");
      (mm >= 0 ? cols[static_cast<std::size_t>(k)].g : cols[static_cast<std::size_t>(k)].h)[idx] = v;
    }
    ++rows;
  }
  const long expected = static_cast<long>(nmax) * (nmax + 2);  // Σ_{n=1..N} (2n+1)
  if (rows != expected)
    throw InputError(path, r.line_no(), 0, "truncated file: expected " + std::to_string(expected) +
                                              " coefficient rows for degree " + std::to_string(nmax) +
                                              ", got " + std::to_string(rows));
  const auto nlast = static_cast<std::size_t>(ntimes - 1);
  const double span = times[nlast] - times[nlast - 1];
  m.rate = empty_set(nmax);
  for (std::size_t i = 0; i < m.rate.g.size(); ++i) {
    m.rate.g[i] = (cols[nlast].g[i] - cols[nlast - 1].g[i]) / span;
    m.rate.h[i] = (cols[nlast].h[i] - cols[nlast - 1].h[i]) / span;
  }
  trim_degree(m.rate);
  cols.pop_back();
  for (auto& c : cols) trim_degree(c);
  m.models = std::move(cols);
  m.epoch = times[0];
  m.delta_epoch = dt;
  m.min_time = tstart;
  m.max_time = tend;
  m.min_height_m = opt.min_height_m.value_or(-1000.0);
  m.max_height_m = opt.max_height_m.value_or(600000.0);
  // Description: the longest header comment line without a URL (IGRF-14:
  // "International Geomagnetic Reference Field -- 14th generation").
  for (const auto& c : comments) {
    const auto pos = c.find("doi.org/");
    if (pos != std::string::npos && m.url.empty()) {
      const auto start = c.rfind("http", pos);
      const auto end = c.find_first_of(" \t", pos);
      m.url = c.substr(start == std::string::npos ? pos : start, end == std::string::npos ? std::string::npos : end - (start == std::string::npos ? pos : start));
    } else if (c.find("http") == std::string::npos && c.size() > m.description.size()) {
      m.description = c;
    }
  }
  if (lower(m.description).find("international geomagnetic reference field") != std::string::npos)
    m.publisher = "IAGA Division V Working Group V-MOD";
  m.source_format = "IAGA SHC";
  return m;
}

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}

void put_f64(std::string& out, double v) {
  std::uint64_t bits = 0;
  static_assert(sizeof bits == sizeof v, "IEEE double expected");
  std::memcpy(&bits, &v, sizeof bits);
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xFFu));
}

void put_set(std::string& out, const CoefficientSet& s) {
  put_u32(out, static_cast<std::uint32_t>(s.degree));  // N
  put_u32(out, static_cast<std::uint32_t>(s.degree));  // M = N
  for (int m = 0; m <= s.degree; ++m)
    for (int n = m; n <= s.degree; ++n) put_f64(out, s.g[CoefficientSet::index(n, m)]);
  for (int m = 1; m <= s.degree; ++m)
    for (int n = m; n <= s.degree; ++n) put_f64(out, s.h[CoefficientSet::index(n, m)]);
}

}  // namespace

std::string model_id_from_name(const std::string& name) {
  std::string id;
  for (char c : name) id.push_back(static_cast<char>(std::toupper(static_cast<unsigned char>(c))));
  if (id.size() >= 8) return id.substr(0, 8);
  while (id.size() < 7) id.push_back('-');
  id.push_back('A');
  return id;
}

ConvertedModel read_model_source(const std::string& path, const ConvertOptions& options) {
  if (options.name.empty()) throw CliError(exit_usage, "a model name is required");
  for (char c : options.name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      throw CliError(exit_usage, "model name '" + options.name + "' may only contain letters, digits, '_', '-', '.'");
  SourceFormat f = options.format;
  if (f == SourceFormat::automatic) {
    const std::string ext = lower(std::filesystem::path(path).extension().string());
    if (ext == ".cof") f = SourceFormat::cof;
    else if (ext == ".shc") f = SourceFormat::shc;
    else throw CliError(exit_usage, "cannot tell the format of " + path + " from its extension (.COF or .shc); use --format");
  }
  ConvertedModel m = f == SourceFormat::cof ? read_cof(path, options) : read_shc(path, options);
  m.name = options.name;
  m.id = model_id_from_name(options.name);
  m.source_file = base_name(path);
  if (!options.release_date.empty()) m.release_date = options.release_date;
  if (!options.description.empty()) m.description = options.description;
  if (!options.url.empty()) m.url = options.url;
  if (!options.publisher.empty()) m.publisher = options.publisher;
  if (!(m.min_height_m < m.max_height_m)) throw CliError(exit_usage, "min height must be below max height");
  return m;
}

std::string wmm_text(const ConvertedModel& m) {
  std::ostringstream o;
  o << "WMMF-2\n"
    << "# A World Magnetic Model (Format 2) file; for the format see\n"
    << "# https://geographiclib.sourceforge.io/C++/doc/magnetic.html#magneticformat\n"
    << "# Converted by 'magcal convert-model' from " << m.source_file << " (" << m.source_format << " format).\n"
    << "# Coefficients are the published Gauss coefficients, unscaled (C_nm = g_n^m, S_nm = h_n^m, nT);\n"
    << "# the last set in the .cof is the secular variation (nT/yr) after the last epoch.\n";
  auto kv = [&](const char* key, const std::string& value) {
    if (value.empty()) return;
    o << key;
    for (std::size_t i = std::strlen(key); i < 16; ++i) o << ' ';
    o << value << "\n";
  };
  kv("Name", m.name);
  kv("Description", m.description);
  kv("URL", m.url);
  kv("Publisher", m.publisher);
  kv("ReleaseDate", m.release_date);
  kv("Radius", fmt("%.15g", m.radius_m));
  kv("NumModels", std::to_string(m.models.size()));
  kv("Epoch", fmt("%.15g", m.epoch));
  kv("DeltaEpoch", fmt("%.15g", m.delta_epoch));
  kv("MinTime", fmt("%.15g", m.min_time));
  kv("MaxTime", fmt("%.15g", m.max_time));
  kv("MinHeight", fmt("%.15g", m.min_height_m));
  kv("MaxHeight", fmt("%.15g", m.max_height_m));
  kv("Normalization", "schmidt");
  kv("Type", "linear");
  kv("ByteOrder", "little");
  kv("ID", m.id);
  return o.str();
}

std::string cof_bytes(const ConvertedModel& m) {
  std::string out = m.id;
  out.resize(8, ' ');
  for (const auto& s : m.models) put_set(out, s);
  put_set(out, m.rate);
  return out;
}

void write_geographiclib_model(const ConvertedModel& model, const std::string& wmm_path) {
  // The .cof first: a reader that sees the new .wmm finds its coefficients.
  AtomicOutputFile cof(wmm_path + ".cof");
  cof.write(cof_bytes(model));
  AtomicOutputFile wmm(wmm_path);
  wmm.write(wmm_text(model));
  cof.commit();
  wmm.commit();
}

}  // namespace magcal::cli
