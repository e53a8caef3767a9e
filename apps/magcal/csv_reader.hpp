#pragma once
// A streaming CSV reader for sensor logs: reads the file in fixed-size chunks,
// so its memory does not grow with the file (only with the longest line, which
// is capped at csv_max_line_bytes).
//
// Accepted dialect (documented in docs/log-format.md):
//  - an optional UTF-8 byte order mark at the start of the file;
//  - LF or CRLF line ends (a lone CR inside a line is an ordinary character);
//  - lines whose first non-blank character is '#' are comments; blank lines
//    (empty or only spaces/tabs) are skipped; both keep the line numbering;
//  - the first other line is the header row;
//  - fields separated by the delimiter (',' by default); spaces and tabs around
//    unquoted fields are trimmed;
//  - a field starting with '"' is quoted: it ends at the next '"' that is not
//    doubled, "" inside it is one '"', and it may contain the delimiter. A quoted
//    field may not span lines (a log never needs that, and an unterminated quote
//    in a truncated file would otherwise swallow the rest of it);
//  - every data row has as many fields as the header (else an error).
// Every error is a cli::InputError(file, line, column, what) with the 1-based
// line and the 1-based character (not byte) column of the offending field.
#include "errors.hpp"

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace magcal::cli {

/// Longest accepted line (bytes, line end included): 1 MiB. A longer line is an
/// error, which also stops binary files without newlines from being buffered whole.
constexpr std::size_t csv_max_line_bytes = std::size_t(1) << 20;

/// Default read chunk (bytes).
constexpr std::size_t csv_default_chunk_bytes = std::size_t(64) << 10;

/// Streams the rows of one CSV file. Not copyable; one pass, forward only.
///
/// Usage:
///     CsvReader csv("log.csv");            // opens and reads the header
///     while (csv.next_row()) {
///       double x = csv.number(3, "mag_x"); // throws InputError with line:column
///     }
class CsvReader {
 public:
  /// Opens `path` ("-": standard input, named "<stdin>") and reads its header row.
  /// @param display_name name used in error messages (default: `path`).
  /// @param chunk_bytes read size; ≥ 16 (small values are for tests).
  /// @throws InputError if the file cannot be opened or read, is a directory, is
  ///   empty (no header: "file is empty" / "no header row: the file has only
  ///   comments and blank lines"), or its header line is malformed or too long.
  explicit CsvReader(const std::string& path, char delimiter = ',',
                     std::size_t chunk_bytes = csv_default_chunk_bytes,
                     std::string display_name = std::string());
  ~CsvReader();
  CsvReader(const CsvReader&) = delete;
  CsvReader& operator=(const CsvReader&) = delete;

  /// The header's field names (trimmed, unquoted), in file order.
  const std::vector<std::string>& header() const { return header_; }
  /// 1-based line number of the header row.
  long header_line() const { return header_line_; }
  /// 1-based character column of header field `i`.
  long header_column(std::size_t i) const { return header_columns_.at(i); }

  /// Advances to the next data row (skipping comments and blank lines).
  /// @return false at the end of the file.
  /// @throws InputError for a row whose field count differs from the header's,
  ///   an unterminated or malformed quoted field, a line over csv_max_line_bytes,
  ///   or a read error.
  bool next_row();

  /// Fields in the current row (equals header().size() after next_row() is true).
  std::size_t field_count() const { return fields_.size(); }
  /// Field `i` of the current row, trimmed and unquoted. Valid until next_row().
  std::string_view field(std::size_t i) const { return fields_[i].text; }
  /// 1-based line number of the current row.
  long line() const { return line_no_; }
  /// 1-based character column where field `i` of the current row starts.
  long column(std::size_t i) const;
  /// Data rows returned so far.
  long rows() const { return rows_; }
  /// The name used in messages.
  const std::string& file() const { return name_; }

  /// Parses field `i` as a finite decimal number (std::from_chars: no locale; a
  /// leading '+' is accepted). `name` is the column's name for the message.
  /// @throws InputError at the field's line:column:
  ///   `column 'NAME': empty field, expected a number`,
  ///   `column 'NAME': expected a number, got "TEXT"`,
  ///   `column 'NAME': expected a finite number, got "nan"` (NaN or ±Inf),
  ///   `column 'NAME': number out of range, got "1e999"`.
  double number(std::size_t i, std::string_view name) const;

  /// Throws InputError(file, line(), column(i), what).
  [[noreturn]] void fail(std::size_t i, const std::string& what) const;
  /// Throws InputError(file, line(), 0, what) (a whole-row problem).
  [[noreturn]] void fail_line(const std::string& what) const;

 private:
  struct Field {
    std::string_view text;
    std::size_t raw_offset;  // byte offset of the field's first raw byte in the line
  };
  bool fill();                      // reads a chunk; false at EOF
  bool next_line(std::string_view& line);  // the next raw line without its line end
  void split(std::string_view line);  // fills fields_
  long char_column(std::size_t byte_offset) const;

  std::string path_;
  std::string name_;
  int fd_{-1};
  bool owns_fd_{false};
  char delim_;
  std::size_t chunk_;
  std::vector<char> buf_;
  std::size_t begin_{0}, end_{0};  // unconsumed bytes in buf_
  bool eof_{false};
  bool last_line_unterminated_{false};
  long next_line_no_{1};
  long line_no_{0};
  long rows_{0};
  std::string_view line_;      // current raw line (into buf_)
  std::vector<Field> fields_;  // reused across rows
  std::string unquoted_;       // scratch for quoted fields, reused
  std::vector<std::string> header_;
  std::vector<long> header_columns_;
  long header_line_{0};
};

/// Parses a plain decimal [-]digits[.digits] with at most 15 significant digits
/// exactly as std::from_chars would (correctly rounded), faster. Returns false
/// (out untouched) for anything else, which the caller hands to from_chars.
bool fast_decimal(const char* begin, const char* end, double& out);

/// A field's text for an error message: at most 40 characters, control bytes
/// escaped (\xNN), in double quotes.
std::string quote_for_message(std::string_view text);

}  // namespace magcal::cli
