#include "csv_reader.hpp"

#include "export_hint.hpp"
#include "progress.hpp"

#include <cerrno>
#include <fcntl.h>
#include <unistd.h>
#include <charconv>
#include <cstdint>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <system_error>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace magcal::cli {

namespace {

bool is_blank(char c) { return c == ' ' || c == '\t'; }

std::string_view trim(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && is_blank(s[b])) ++b;
  while (e > b && is_blank(s[e - 1])) --e;
  return s.substr(b, e - b);
}

}  // namespace

bool fast_decimal(const char* b, const char* e, double& out) {
  // Clinger's fast path: with at most 15 significant digits the mantissa is an
  // exact double, 10^k (k ≤ 22) is exact, so one division is correctly rounded
  // and the result equals std::from_chars'. Anything else goes to from_chars.
  static constexpr double pow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                     1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                     1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const char* p = b;
  const bool neg = p != e && *p == '-';
  if (neg) ++p;
  std::uint64_t m = 0;
  int digits = 0, frac = 0;
  const char* int_start = p;
  while (p != e && static_cast<unsigned>(*p - '0') < 10u) {
    m = m * 10 + static_cast<unsigned>(*p - '0');
    ++p;
    ++digits;
  }
  const bool have_int = p != int_start;
  if (p != e && *p == '.') {
    ++p;
    const char* f0 = p;
    while (p != e && static_cast<unsigned>(*p - '0') < 10u) {
      m = m * 10 + static_cast<unsigned>(*p - '0');
      ++p;
      ++digits;
    }
    frac = static_cast<int>(p - f0);
    if (!have_int && frac == 0) return false;
  } else if (!have_int) {
    return false;
  }
  if (p != e || digits > 15 || frac > 22) return false;
  const double v = static_cast<double>(m) / pow10[frac];
  out = neg ? -v : v;
  return true;
}

std::string quote_for_message(std::string_view text) {
  constexpr std::size_t max_chars = 40;
  std::string out = "\"";
  std::size_t chars = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if ((c & 0xC0) != 0x80 && ++chars > max_chars) {
      out += "...";
      break;
    }
    if (c < 0x20 || c == 0x7F) {
      static const char hex[] = "0123456789abcdef";
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else if (c == '"') {
      out += "\\\"";
    } else {
      out += static_cast<char>(c);
    }
  }
  out += '"';
  return out;
}

CsvReader::CsvReader(const std::string& path, char delimiter, std::size_t chunk_bytes,
                     std::string display_name)
    : path_(path),
      name_(display_name.empty() ? path : std::move(display_name)),
      delim_(delimiter),
      chunk_(chunk_bytes < 16 ? 16 : chunk_bytes) {
  std::error_code ec;
  if (std::filesystem::is_directory(path_, ec)) {
    const std::string hint = px4_directory_hint(path_);  // a ulog2csv folder: say how to convert it
    throw InputError(name_, 0, 0, hint.empty() ? std::string("is a directory, expected a CSV file") : hint);
  }
  if (path_ == "-") {
    fd_ = STDIN_FILENO;
    if (name_ == "-") name_ = "<stdin>";
  } else {
    fd_ = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw InputError(name_, 0, 0, std::string("cannot open: ") + std::strerror(errno));
    owns_fd_ = true;
  }
  buf_.resize(chunk_ + 4);

  // A UTF-8 byte order mark (phones' and spreadsheets' exports) is not data.
  while (end_ - begin_ < 3 && fill()) {
  }
  if (end_ - begin_ >= 3 && std::memcmp(buf_.data() + begin_, "\xEF\xBB\xBF", 3) == 0) begin_ += 3;
  if (end_ == begin_) throw InputError(name_, 0, 0, "file is empty, expected a CSV header row");

  std::string_view line;
  while (next_line(line)) {
    const std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    split(line);
    header_line_ = line_no_;
    header_.reserve(fields_.size());
    header_columns_.reserve(fields_.size());
    // Columns in one pass (raw offsets increase): column(i) per field would be
    // quadratic in the line length for a hostile header of 10^5 fields.
    long col = 1;
    std::size_t pos = 0;
    for (std::size_t i = 0; i < fields_.size(); ++i) {
      const std::size_t off = fields_[i].raw_offset;
      for (; pos < off && pos < line_.size(); ++pos)
        if ((static_cast<unsigned char>(line_[pos]) & 0xC0) != 0x80) ++col;
      header_.emplace_back(fields_[i].text);
      header_columns_.push_back(off > line_.size() ? col + static_cast<long>(off - line_.size()) : col);
    }
    return;
  }
  throw InputError(name_, 0, 0,
                   "no header row: the file has only comments and blank lines");
}

CsvReader::~CsvReader() {
  if (owns_fd_) ::close(fd_);
}

bool CsvReader::fill() {
  if (eof_) return false;
  // Keep the unconsumed tail at the front, then append one chunk.
  if (begin_ > 0) {
    std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  // + 16: split() loads 16 bytes at a time and may read past a line's end.
  if (buf_.size() < end_ + chunk_ + 16) buf_.resize(end_ + chunk_ + 16);
  // read(2), not fread: a pipe (monitor reading a live log) delivers what it
  // has without waiting for a whole chunk.
  ssize_t n;
  do {
    n = ::read(fd_, buf_.data() + end_, chunk_);
  } while (n < 0 && errno == EINTR);
  if (n < 0) throw InputError(name_, next_line_no_, 0, std::string("read error: ") + std::strerror(errno));
  if (n == 0) eof_ = true;
  count_bytes_read(static_cast<std::size_t>(n));
  end_ += static_cast<std::size_t>(n);
  return n > 0;
}

bool CsvReader::next_line(std::string_view& line) {
  std::size_t scanned = 0;  // bytes after begin_ known to hold no '\n'
  for (;;) {
    const char* start = buf_.data() + begin_;
    const std::size_t avail = end_ - begin_;
    const void* nl = avail > scanned ? std::memchr(start + scanned, '\n', avail - scanned) : nullptr;
    std::size_t len;
    bool terminated = true;
    if (nl) {
      len = static_cast<std::size_t>(static_cast<const char*>(nl) - start);
    } else if (avail >= csv_max_line_bytes) {
      len = avail;  // reported below
    } else if (!eof_) {
      scanned = avail;
      fill();
      continue;
    } else if (avail == 0) {
      return false;
    } else {
      len = avail;
      terminated = false;
    }
    line_no_ = next_line_no_++;
    if (len + (terminated ? 1 : 0) > csv_max_line_bytes)
      throw InputError(name_, line_no_, 0,
                       "line is longer than " + std::to_string(csv_max_line_bytes) +
                           " bytes (the limit is 1 MiB): not a CSV log, or its line ends are "
                           "missing");
    line = std::string_view(start, len);
    begin_ += len + (terminated ? 1 : 0);
    last_line_unterminated_ = !terminated;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    line_ = line;
    return true;
  }
}

long CsvReader::char_column(std::size_t byte_offset) const {
  long col = 1;
  const std::size_t n = byte_offset < line_.size() ? byte_offset : line_.size();
  for (std::size_t i = 0; i < n; ++i)
    if ((static_cast<unsigned char>(line_[i]) & 0xC0) != 0x80) ++col;
  if (byte_offset > line_.size()) col += static_cast<long>(byte_offset - line_.size());
  return col;
}

long CsvReader::column(std::size_t i) const { return char_column(fields_.at(i).raw_offset); }

void CsvReader::split(std::string_view line) {
  fields_.clear();
  const char* base = line.data();
  const std::size_t n = line.size();
  // Fast path: one pass over the line splitting at the delimiter; a quote sends
  // the line to the general path below (so does a '"' delimiter).
  if (delim_ != '"') {
    const auto add = [this, base](std::size_t b, std::size_t e) {
      while (b < e && is_blank(base[b])) ++b;
      while (e > b && is_blank(base[e - 1])) --e;
      fields_.push_back(Field{std::string_view(base + b, e - b), b});
    };
    std::size_t start = 0;
    std::size_t i = 0;
    bool quoted = false;
#if defined(__SSE2__)
    // 16 bytes at a time: bit k of dm/qm marks a delimiter/quote at i + k. The
    // last load may run past the line into the rest of buf_ (masked off), never
    // past the buffer: fill() keeps 16 bytes after the data, and a line not in
    // buf_ (none today) is finished by the bytewise loop below.
    const char* buf0 = buf_.data();
    const char* readable_end =
        base >= buf0 && base + n <= buf0 + buf_.size() ? buf0 + buf_.size() : base + n;
    const __m128i vd = _mm_set1_epi8(delim_);
    const __m128i vq = _mm_set1_epi8('"');
    for (; i < n && readable_end - (base + i) >= 16; i += 16) {
      const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(base + i));
      unsigned dm = static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(x, vd)));
      unsigned qm = static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(x, vq)));
      if (n - i < 16) {
        const unsigned keep = (1u << (n - i)) - 1u;
        dm &= keep;
        qm &= keep;
      }
      if (qm != 0) {
        quoted = true;
        break;
      }
      while (dm != 0) {
        const std::size_t j = i + static_cast<std::size_t>(__builtin_ctz(dm));
        add(start, j);
        start = j + 1;
        dm &= dm - 1;
      }
    }
#endif
    for (; !quoted && i < n; ++i) {
      const char c = base[i];
      if (c == '"') {
        quoted = true;
      } else if (c == delim_) {
        add(start, i);
        start = i + 1;
      }
    }
    if (!quoted) {
      add(start, n);
      return;
    }
    fields_.clear();
  }
  // Quoted fields are unescaped into unquoted_, sized once so views stay valid.
  if (unquoted_.size() < n) unquoted_.resize(n);
  char* out = unquoted_.data();
  std::size_t pos = 0;
  for (;;) {
    std::size_t b = pos;
    while (b < n && is_blank(base[b])) ++b;
    if (b < n && base[b] == '"') {
      const std::size_t open = b;
      char* o = out;
      std::size_t p = b + 1;
      for (;;) {
        const void* q = p < n ? std::memchr(base + p, '"', n - p) : nullptr;
        if (!q) {
          fields_.push_back(Field{std::string_view(), open});
          fail(fields_.size() - 1,
               "unterminated quoted field (no closing '\"' on this line)");
        }
        const std::size_t qi = static_cast<std::size_t>(static_cast<const char*>(q) - base);
        std::memcpy(o, base + p, qi - p);
        o += qi - p;
        if (qi + 1 < n && base[qi + 1] == '"') {
          *o++ = '"';
          p = qi + 2;
          continue;
        }
        p = qi + 1;
        break;
      }
      fields_.push_back(Field{std::string_view(out, static_cast<std::size_t>(o - out)), open});
      out = o;
      while (p < n && is_blank(base[p])) ++p;
      if (p == n) return;
      if (base[p] != delim_) {
        fields_.back().raw_offset = p;  // point at the offending character
        fail(fields_.size() - 1, std::string("unexpected character '") + base[p] +
                                     "' after a closing quote (write a '\"' inside a quoted "
                                     "field as \"\")");
      }
      pos = p + 1;
      continue;
    }
    const void* d = std::memchr(base + pos, delim_, n - pos);
    const std::size_t stop = d ? static_cast<std::size_t>(static_cast<const char*>(d) - base) : n;
    std::size_t e = stop;
    if (b > stop) b = stop;
    while (e > b && is_blank(base[e - 1])) --e;
    fields_.push_back(Field{std::string_view(base + b, e - b), b});
    if (!d) return;
    pos = stop + 1;
  }
}

bool CsvReader::next_row() {
  std::string_view line;
  while (next_line(line)) {
    // Comment and blank test on the first non-blank byte only (cheap).
    std::size_t i = 0;
    while (i < line.size() && is_blank(line[i])) ++i;
    if (i == line.size() || line[i] == '#') continue;
    split(line);
    ++rows_;
    const std::size_t want = header_.size();
    if (fields_.size() > want) {
      fail(want, "expected " + std::to_string(want) + " fields as in the header, got " +
                     std::to_string(fields_.size()));
    }
    if (fields_.size() < want) {
      std::string msg = "expected " + std::to_string(want) + " fields as in the header, got " +
                        std::to_string(fields_.size()) + " (the row ends before column '" +
                        header_[fields_.size()] + "')";
      if (last_line_unterminated_) msg += "; the file ends in the middle of a line: truncated?";
      throw InputError(name_, line_no_, char_column(line_.size()), msg);
    }
    return true;
  }
  return false;
}

double CsvReader::number(std::size_t i, std::string_view name) const {
  const std::string_view t = fields_[i].text;
  if (t.empty()) fail(i, "column '" + std::string(name) + "': empty field, expected a number");
  const char* b = t.data();
  const char* e = b + t.size();
  if (*b == '+' && e - b > 1 && b[1] != '-' && b[1] != '+') ++b;
  double v = 0.0;
  if (fast_decimal(b, e, v)) return v;
  const auto r = std::from_chars(b, e, v, std::chars_format::general);
  if (r.ec == std::errc::result_out_of_range)
    fail(i, "column '" + std::string(name) + "': number out of range, got " + quote_for_message(t));
  if (r.ec != std::errc() || r.ptr != e)
    fail(i, "column '" + std::string(name) + "': expected a number, got " + quote_for_message(t));
  if (!std::isfinite(v))
    fail(i, "column '" + std::string(name) + "': expected a finite number, got " +
                quote_for_message(t));
  return v;
}

void CsvReader::fail(std::size_t i, const std::string& what) const {
  throw InputError(name_, line_no_, i < fields_.size() ? column(i) : char_column(line_.size()),
                   what);
}

void CsvReader::fail_line(const std::string& what) const {
  throw InputError(name_, line_no_, 0, what);
}

}  // namespace magcal::cli
