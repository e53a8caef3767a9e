// Hostile and messy logs through the whole LogReader (the CSV-level cases are in
// test_csv_reader.cpp, the log contract's in test_log_reader.cpp): one
// TEST_CASE per class of input not covered there, each asserting the exact message.
#include "io_test_support.hpp"
#include "log_reader.hpp"

#include <string>
#include <vector>

using namespace magcal::cli;
using magcal::test::input_error;
using magcal::test::write_tmp;

namespace {

const std::string header =
    "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,decimal_year";

/// Reads the whole log; returns the records' lines.
std::vector<long> lines_of(const std::string& path) {
  LogReader r(path, LogOptions(), LogWarningHandler());
  std::vector<long> lines;
  LogRecord rec;
  while (r.next(rec)) lines.push_back(rec.line);
  return lines;
}

std::string error_of(const std::string& name, const std::string& content) {
  const auto p = write_tmp(name, content);
  return input_error([&] { lines_of(p); });
}

}  // namespace

TEST_CASE("hostile: a UTF-8 BOM before the header of a log", "[hostile]") {
  const std::string bom = "\xEF\xBB\xBF";
  CHECK(lines_of(write_tmp("hostile_bom.csv", bom + header + "\n0,1,2,3,0,0,0,0,0,0,2026\n")) ==
        std::vector<long>{2});
  // The BOM is not part of the first column's name, and columns count after it.
  CHECK(error_of("hostile_bom_bad.csv", bom + header + "\nx,1,2,3,0,0,0,0,0,0,2026\n") ==
        "hostile_bom_bad.csv:2:1: column 'time_s': expected a number, got \"x\"");
}

TEST_CASE("hostile: CRLF line ends in a log", "[hostile]") {
  std::string s = header + "\r\n0,1,2,3,0,0,0,0,0,0,2026\r\n1,1,2,3,0,0,0,0,0,0,2026\r\n";
  CHECK(lines_of(write_tmp("hostile_crlf.csv", s)) == std::vector<long>{2, 3});
  // The CR is not part of the last field.
  CHECK(error_of("hostile_crlf_bad.csv", header + "\r\n0,1,2,3,0,0,0,0,0,0,20x6\r\n") ==
        "hostile_crlf_bad.csv:2:21: column 'decimal_year': expected a number, got \"20x6\"");
}

TEST_CASE("hostile: comment and blank lines inside a log", "[hostile]") {
  const std::string s = "# exported 2026-06-01\n\n" + header +
                        "\n  # pause\n0,1,2,3,0,0,0,0,0,0,2026\n\t\n1,1,2,3,0,95,0,0,0,0,2026\n";
  CHECK(error_of("hostile_comments.csv", s) ==
        "hostile_comments.csv:7:11: column 'pitch_deg': expected pitch in [-90, 90] degrees, got 95");
}

TEST_CASE("hostile: quoted fields in a log", "[hostile]") {
  std::string s = header + "\n\"0\", \"1.5\" ,2,3,0,0,0,0,0,0,2026\n";
  CHECK(lines_of(write_tmp("hostile_quoted.csv", s)) == std::vector<long>{2});
  // Blanks around a quoted field are trimmed, blanks inside it are data.
  CHECK(error_of("hostile_quoted_blank.csv", header + "\n0,\" 1.5\",2,3,0,0,0,0,0,0,2026\n") ==
        "hostile_quoted_blank.csv:2:3: column 'mag_x': expected a number, got \" 1.5\"");
  CHECK(error_of("hostile_quoted_text.csv", header + "\n0,\"1,5\",2,3,0,0,0,0,0,0,2026\n") ==
        "hostile_quoted_text.csv:2:3: column 'mag_x': expected a number, got \"1,5\"");
  CHECK(error_of("hostile_quoted_open.csv", header + "\n0,\"1,2,3,0,0,0,0,0,0,2026\n") ==
        "hostile_quoted_open.csv:2:3: unterminated quoted field (no closing '\"' on this line)");
}

TEST_CASE("hostile: rows much longer and shorter than the header in a log", "[hostile]") {
  CHECK(error_of("hostile_long_row.csv", header + "\n0,1,2,3,0,0,0,0,0,0,2026" + std::string(500, ',') + "\n") ==
        "hostile_long_row.csv:2:26: expected 11 fields as in the header, got 511");
  CHECK(error_of("hostile_short_row.csv", header + "\n0,1,2,3,0,0,0,0,0,0,2026\n7\n") ==
        "hostile_short_row.csv:3:2: expected 11 fields as in the header, got 1 (the row ends "
        "before column 'mag_x')");
}

TEST_CASE("hostile: binary garbage instead of a log", "[hostile]") {
  std::string junk;
  for (int i = 0; i < 4096; ++i) junk += static_cast<char>((i * 131 + 7) % 251 + 1);
  const std::string msg = error_of("hostile_binary.csv", junk);
  // Whatever the bytes, the result is an InputError at the header line.
  CHECK(msg.rfind("hostile_binary.csv:1: missing column 'time_s'", 0) == 0);
}
