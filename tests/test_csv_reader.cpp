#include "csv_reader.hpp"
#include "io_test_support.hpp"

#include <charconv>
#include <cstdint>
#include <cstring>
#include <unistd.h>
#include <vector>

using namespace magcal::cli;
using magcal::test::input_error;
using magcal::test::write_tmp;

namespace {

/// All rows of a file as strings, read with a given chunk size.
std::vector<std::vector<std::string>> rows_of(const std::string& path, std::size_t chunk = 64 << 10) {
  CsvReader csv(path, ',', chunk);
  std::vector<std::vector<std::string>> out;
  out.push_back(csv.header());
  while (csv.next_row()) {
    std::vector<std::string> r;
    for (std::size_t i = 0; i < csv.field_count(); ++i) r.emplace_back(csv.field(i));
    out.push_back(r);
  }
  return out;
}

using Rows = std::vector<std::vector<std::string>>;

}  // namespace

TEST_CASE("csv: header, rows, trimming, LF", "[csv]") {
  const auto p = write_tmp("csv_basic.csv", "a,b , c\n1, 2,3\n4,5,6\n");
  CHECK(rows_of(p) == Rows{{"a", "b", "c"}, {"1", "2", "3"}, {"4", "5", "6"}});
  CsvReader csv(p);
  CHECK(csv.header_line() == 1);
  REQUIRE(csv.next_row());
  CHECK(csv.line() == 2);
  CHECK(csv.number(1, "b") == 2.0);
  CHECK(csv.column(0) == 1);
  CHECK(csv.column(1) == 4);  // "1, 2": the trimmed field starts at character 4
  CHECK(csv.column(2) == 6);
}

TEST_CASE("csv: CRLF line ends", "[csv]") {
  const auto p = write_tmp("csv_crlf.csv", "a,b\r\n1,2\r\n3,4\r\n");
  CHECK(rows_of(p) == Rows{{"a", "b"}, {"1", "2"}, {"3", "4"}});
}

TEST_CASE("csv: UTF-8 byte order mark", "[csv]") {
  const auto p = write_tmp("csv_bom.csv", "\xEF\xBB\xBFtime_s,x\n1,2\n");
  CHECK(rows_of(p) == Rows{{"time_s", "x"}, {"1", "2"}});
}

TEST_CASE("csv: comment and blank lines keep the line numbers", "[csv]") {
  const auto p = write_tmp("csv_comments.csv",
                           "# exported by a phone\n\na,b\n  # a comment\n1,2\n   \n\t\n3,x\n");
  CsvReader csv(p);
  CHECK(csv.header_line() == 3);
  REQUIRE(csv.next_row());
  CHECK(csv.line() == 5);
  REQUIRE(csv.next_row());
  CHECK(csv.line() == 8);
  CHECK(input_error([&] { csv.number(1, "b"); }) ==
        "csv_comments.csv:8:3: column 'b': expected a number, got \"x\"");
  CHECK_FALSE(csv.next_row());
  CHECK(csv.rows() == 2);
}

TEST_CASE("csv: quoted fields with delimiters and doubled quotes", "[csv]") {
  const auto p = write_tmp("csv_quoted.csv",
                           "\"time_s\",\"a, b\",c\n\"1.5\",\"say \"\"hi\"\"\", \"\" \n");
  CHECK(rows_of(p) == Rows{{"time_s", "a, b", "c"}, {"1.5", "say \"hi\"", ""}});
  CsvReader csv(p);
  REQUIRE(csv.next_row());
  CHECK(csv.number(0, "time_s") == 1.5);
  CHECK(csv.column(1) == 7);
  CHECK(input_error([&] { csv.number(2, "c"); }) ==
        "csv_quoted.csv:2:21: column 'c': empty field, expected a number");
}

TEST_CASE("csv: malformed quotes", "[csv]") {
  CHECK(input_error([] { rows_of(write_tmp("csv_unterminated.csv", "a,b\n1,\"2\n3,4\n")); }) ==
        "csv_unterminated.csv:2:3: unterminated quoted field (no closing '\"' on this line)");
  CHECK(input_error([] { rows_of(write_tmp("csv_afterquote.csv", "a,b\n1,\"2\"x\n")); }) ==
        "csv_afterquote.csv:2:6: unexpected character 'x' after a closing quote (write a '\"' "
        "inside a quoted field as \"\")");
}

TEST_CASE("csv: empty file and header-less file", "[csv]") {
  CHECK(input_error([] { CsvReader c(write_tmp("csv_empty.csv", "")); }) ==
        "csv_empty.csv: file is empty, expected a CSV header row");
  CHECK(input_error([] { CsvReader c(write_tmp("csv_bom_only.csv", "\xEF\xBB\xBF")); }) ==
        "csv_bom_only.csv: file is empty, expected a CSV header row");
  CHECK(input_error([] { CsvReader c(write_tmp("csv_only_comments.csv", "# x\n\n#y\n")); }) ==
        "csv_only_comments.csv: no header row: the file has only comments and blank lines");
  CHECK(input_error([] { CsvReader c(magcal::test::tmp_dir().string() + "/does_not_exist.csv"); }) ==
        "does_not_exist.csv: cannot open: No such file or directory");
  CHECK(input_error([] { CsvReader c(magcal::test::tmp_dir().string()); }).find(
            "is a directory, expected a CSV file") != std::string::npos);
}

TEST_CASE("csv: ragged lines", "[csv]") {
  CHECK(input_error([] { rows_of(write_tmp("csv_long_row.csv", "a,b,c\n1,2,3\n1,2,3,4\n")); }) ==
        "csv_long_row.csv:3:7: expected 3 fields as in the header, got 4");
  CHECK(input_error([] { rows_of(write_tmp("csv_short_row.csv", "a,b,c\n1,2\n")); }) ==
        "csv_short_row.csv:2:4: expected 3 fields as in the header, got 2 (the row ends before "
        "column 'c')");
  // A log cut off mid-line (no final line end) says so.
  CHECK(input_error([] { rows_of(write_tmp("csv_truncated.csv", "a,b,c\n1,2,3\n4,5")); }) ==
        "csv_truncated.csv:3:4: expected 3 fields as in the header, got 2 (the row ends before "
        "column 'c'); the file ends in the middle of a line: truncated?");
  // A complete last line without a line end is fine.
  CHECK(rows_of(write_tmp("csv_no_final_newline.csv", "a\n1")) == Rows{{"a"}, {"1"}});
}

TEST_CASE("csv: a line over the 1 MiB limit", "[csv]") {
  std::string s = "a,b\n1,2\n";
  s += std::string(csv_max_line_bytes + 10, '7');
  s += "\n";
  const auto p = write_tmp("csv_huge_line.csv", s);
  CHECK(input_error([&] { rows_of(p); }) ==
        "csv_huge_line.csv:3: line is longer than 1048576 bytes (the limit is 1 MiB): not a CSV "
        "log, or its line ends are missing");
  // Exactly at the limit (line end included) is accepted.
  std::string ok = "a\n" + std::string(csv_max_line_bytes - 1, '1') + "\n";
  CHECK(rows_of(write_tmp("csv_limit_line.csv", ok)).size() == 2);
  // No newline at all (e.g. a binary file): stops at the limit, never buffers the file.
  CHECK(input_error([] { CsvReader c(write_tmp("csv_binary.csv", std::string(3u << 20, '\0'))); }) ==
        "csv_binary.csv:1: line is longer than 1048576 bytes (the limit is 1 MiB): not a CSV "
        "log, or its line ends are missing");
}

TEST_CASE("csv: numbers", "[csv]") {
  const auto p = write_tmp("csv_numbers.csv",
                           "v\n1.5\n+2\n-3e-2\nabc\nnan\n-inf\n\n1e999\n0x10\n1,5\n");
  CsvReader csv(p);
  REQUIRE(csv.next_row());
  CHECK(csv.number(0, "v") == 1.5);
  REQUIRE(csv.next_row());
  CHECK(csv.number(0, "v") == 2.0);
  REQUIRE(csv.next_row());
  CHECK(csv.number(0, "v") == -0.03);
  REQUIRE(csv.next_row());
  CHECK(input_error([&] { csv.number(0, "v"); }) ==
        "csv_numbers.csv:5:1: column 'v': expected a number, got \"abc\"");
  REQUIRE(csv.next_row());
  CHECK(input_error([&] { csv.number(0, "v"); }) ==
        "csv_numbers.csv:6:1: column 'v': expected a finite number, got \"nan\"");
  REQUIRE(csv.next_row());
  CHECK(input_error([&] { csv.number(0, "v"); }) ==
        "csv_numbers.csv:7:1: column 'v': expected a finite number, got \"-inf\"");
  REQUIRE(csv.next_row());  // the blank line 8 is skipped
  CHECK(input_error([&] { csv.number(0, "v"); }) ==
        "csv_numbers.csv:9:1: column 'v': number out of range, got \"1e999\"");
  REQUIRE(csv.next_row());
  CHECK(input_error([&] { csv.number(0, "v"); }) ==
        "csv_numbers.csv:10:1: column 'v': expected a number, got \"0x10\"");
  // A decimal comma splits the field: the row then has too many fields.
  CHECK(input_error([&] { csv.next_row(); }) ==
        "csv_numbers.csv:11:3: expected 1 fields as in the header, got 2");
}

TEST_CASE("csv: columns count characters, not bytes, control bytes are escaped", "[csv]") {
  const auto p = write_tmp("csv_utf8.csv", "name,v\n\xC2\xB5T \xE2\x80\x94,x\x01y\n");
  CsvReader csv(p);
  REQUIRE(csv.next_row());
  CHECK(csv.column(1) == 6);
  CHECK(input_error([&] { csv.number(1, "v"); }) ==
        "csv_utf8.csv:2:6: column 'v': expected a number, got \"x\\x01y\"");
}

TEST_CASE("csv: results do not depend on the chunk size", "[csv]") {
  std::string s = "\xEF\xBB\xBF# c\r\ntime_s,\"q,w\",z\r\n";
  for (int i = 0; i < 300; ++i)
    s += std::to_string(i) + ",\"" + std::to_string(i * 7) + "\"\"x\"," + std::to_string(-i) +
         (i % 3 ? "\r\n" : "\n") + (i % 17 ? "" : "# comment\n\n");
  const auto p = write_tmp("csv_chunks.csv", s);
  const Rows ref = rows_of(p);
  REQUIRE(ref.size() == 301);
  CHECK(ref[1] == std::vector<std::string>{"0", "0\"x", "0"});
  for (std::size_t chunk : {16u, 17u, 31u, 64u, 1000u}) {
    INFO("chunk " << chunk);
    CHECK(rows_of(p, chunk) == ref);
  }
}

TEST_CASE("csv: a pipe delivers rows as they arrive (live monitoring)", "[csv]") {
  int fds[2];
  REQUIRE(::pipe(fds) == 0);
  const std::string first = "a,b\n1,2\n";
  REQUIRE(::write(fds[1], first.data(), first.size()) == static_cast<ssize_t>(first.size()));
  {
    CsvReader csv("/dev/fd/" + std::to_string(fds[0]), ',', 64 << 10, "live");
    REQUIRE(csv.next_row());  // returns without the writer closing the pipe
    CHECK(csv.number(1, "b") == 2.0);
    const std::string more = "3,4\n";
    REQUIRE(::write(fds[1], more.data(), more.size()) == 4);
    ::close(fds[1]);
    REQUIRE(csv.next_row());
    CHECK(csv.field(0) == "3");
    CHECK_FALSE(csv.next_row());
    CHECK(csv.file() == "live");
  }
  ::close(fds[0]);
}

TEST_CASE("csv: the decimal fast path equals std::from_chars", "[csv]") {
  std::uint64_t state = 12345;
  const auto next = [&state] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return state >> 11;
  };
  for (int i = 0; i < 200000; ++i) {
    std::string t = (next() % 2) ? "-" : "";
    const int int_digits = static_cast<int>(next() % 8);
    const int frac_digits = static_cast<int>(next() % 9);
    for (int k = 0; k < int_digits; ++k) t += static_cast<char>('0' + next() % 10);
    if (frac_digits > 0 || int_digits == 0) t += '.';
    for (int k = 0; k < frac_digits; ++k) t += static_cast<char>('0' + next() % 10);
    double fast = 0, ref = 0;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), ref);
    const bool ok = fast_decimal(t.data(), t.data() + t.size(), fast);
    if (r.ec != std::errc() || r.ptr != t.data() + t.size()) {
      INFO(t);
      CHECK_FALSE(ok);
      continue;
    }
    if (ok && fast != ref) {
      INFO(t);
      CHECK(fast == ref);
    }
  }
  double v = 7;
  for (const char* bad : {"", "-", ".", "-.", "1e3", "1.2.3", "0x1", "1234567890123456", "+1"}) {
    INFO(bad);
    CHECK_FALSE(fast_decimal(bad, bad + std::strlen(bad), v));
  }
  CHECK(v == 7);
  const char* half = "-0.5";
  CHECK(fast_decimal(half, half + 4, v));
  CHECK(v == -0.5);
}

namespace {

/// The fast path's contract, written independently of it: [-]digits[.digits]
/// (at least one digit on one side) with at most 15 digits in all, leading
/// zeros counted.
bool plain_decimal_15(const std::string& t) {
  std::size_t i = t.size() > 0 && t[0] == '-' ? 1 : 0;
  std::size_t digits = 0;
  bool dot = false;
  for (; i < t.size(); ++i) {
    if (t[i] >= '0' && t[i] <= '9') {
      ++digits;
    } else if (t[i] == '.' && !dot) {
      dot = true;
    } else {
      return false;
    }
  }
  return digits >= 1 && digits <= 15;
}

std::uint64_t bits_of(double v) {
  std::uint64_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
}

}  // namespace

TEST_CASE("csv: fast_decimal matches std::from_chars bit for bit on 200k mixed strings", "[csv]") {
  std::uint64_t state = 2024;
  const auto next = [&state] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return state >> 11;
  };
  const auto digits = [&next](std::string& t, int n, bool zeros) {
    for (int k = 0; k < n; ++k) t += zeros && next() % 2 ? '0' : static_cast<char>('0' + next() % 10);
  };
  // Junk includes bytes next to '0'..'9' ('/' ':'), high bytes and NUL, which
  // the 8-byte digit test must reject.
  static const char junk[] = {'-', '+', '.', 'e', 'E', ' ', '/', ':', 'x', '\0', '\x80', '\xff', '5'};
  std::vector<std::string> cases = {"",      "-",       ".",       "-.",       "-.5",   "5.",
                                    "-5.",   ".5",      "0",       "-0",       "00000000",
                                    "-0.0",  "1e3",     "1.2.3",   "0x1",      "+1",    "1-",
                                    "--1",   "12345678", "123456789", "1234567.8", "12345678.",
                                    ".12345678", "123456789012345", "1234567890123456",
                                    "0.00000000000001", "0.000000000000001", "99999999.9999999",
                                    "999999999999999", "-999999999999999.", "0.996435679",
                                    "51.080000000", "-114.130000000", "2026.413698630"};
  for (int i = 0; i < 200000; ++i) {
    std::string t = next() % 3 == 0 ? "-" : "";
    // Digit counts 0..20 on both sides, often near the 8-byte boundaries.
    const auto count = [&next] {
      return next() % 2 ? static_cast<int>(next() % 21) : static_cast<int>(6 + next() % 5) + (next() % 2 ? 8 : 0);
    };
    const int int_digits = count(), frac_digits = count();
    const bool zeros = next() % 4 == 0;
    digits(t, int_digits, zeros);
    if (next() % 5 != 0) t += '.';
    digits(t, frac_digits, zeros);
    switch (next() % 8) {
      case 0:
        if (!t.empty()) t[next() % t.size()] = junk[next() % sizeof junk];
        break;
      case 1: t += junk[next() % sizeof junk]; break;
      default: break;
    }
    cases.push_back(std::move(t));
  }
  int failures = 0;
  for (const std::string& t : cases) {
    // Digits either side: a read outside [begin, end) would change the result.
    const std::string buf = "77777777" + t + "77777777";
    const char* b = buf.data() + 8;
    const char* e = b + t.size();
    double fast = 42.0, ref = 0.0;
    const bool ok = fast_decimal(b, e, fast);
    const auto r = std::from_chars(b, e, ref);
    const bool ref_ok = r.ec == std::errc() && r.ptr == e;
    const bool want = plain_decimal_15(t);
    const bool good = ok == want && (ok ? ref_ok && bits_of(fast) == bits_of(ref) : bits_of(fast) == bits_of(42.0));
    if (!good && ++failures <= 10) {
      INFO("\"" << t << "\" fast_decimal " << ok << " " << fast << ", contract " << want
                << ", from_chars " << ref_ok << " " << ref);
      CHECK(good);
    }
  }
  CHECK(failures == 0);
}

namespace {

/// One field of a generated line, with what the reader must give for it.
struct GenField {
  std::string raw;      // as written in the line
  std::string text;     // trimmed, unquoted
  std::size_t offset;   // byte offset (in raw) of the reported column
};

}  // namespace

TEST_CASE("csv: split equals a reference around the 16-byte blocks", "[csv]") {
  // Lines of 4 fields whose delimiters, quotes and blanks fall everywhere in
  // and around the 16-byte loads (short lines, positions 14-18 and 30-34,
  // lines ending mid-block with the next line's delimiters in the same load).
  std::uint64_t state = 77;
  const auto next = [&state] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return state >> 11;
  };
  for (const char delim : {',', ';'}) {
    const auto plain = [&](std::size_t len) {
      static const char alphabet[] = {'a', '1', '.', ' ', '\t', '-', 'x'};
      std::string s;
      for (std::size_t k = 0; k < len; ++k) s += alphabet[next() % sizeof alphabet];
      return s;
    };
    const auto make_field = [&](std::size_t len, bool quoted) {
      GenField f;
      if (!quoted) {
        f.raw = plain(len);
        const std::size_t b = f.raw.find_first_not_of(" \t");
        const std::size_t e = f.raw.find_last_not_of(" \t");
        f.offset = b == std::string::npos ? f.raw.size() : b;
        f.text = b == std::string::npos ? "" : f.raw.substr(b, e - b + 1);
        return f;
      }
      const std::string lead(next() % 3, ' '), trail(next() % 2, '\t');
      std::string inner;
      for (std::size_t k = 0; k < len; ++k) {
        const auto r = next() % 6;
        inner += r == 0 ? delim : r == 1 ? ' ' : static_cast<char>('a' + r);
      }
      if (next() % 3 == 0) inner.insert(next() % (inner.size() + 1), 1, '"');  // written doubled
      f.text = inner;
      std::string esc;
      for (char c : inner) esc += c == '"' ? std::string("\"\"") : std::string(1, c);
      f.raw = lead + "\"" + esc + "\"" + trail;
      f.offset = lead.size();
      return f;
    };
    std::string file = std::string("h0") + delim + "h1" + delim + "h2" + delim + "h3\n";
    std::vector<std::vector<GenField>> want;
    for (int row = 0; row < 6000; ++row) {
      std::vector<GenField> fields;
      const bool any_quote = row % 5 == 0;
      for (int k = 0; k < 4; ++k) {
        // Mostly 12-20 bytes so the delimiters sweep the block edges.
        const std::size_t len = row < 64 && k == 0 ? static_cast<std::size_t>(row % 40)
                                                   : next() % 3 == 0 ? next() % 40 : 12 + next() % 9;
        fields.push_back(make_field(len, any_quote && next() % 2 == 0));
      }
      std::string line;
      for (int k = 0; k < 4; ++k) line += (k ? std::string(1, delim) : std::string()) + fields[static_cast<std::size_t>(k)].raw;
      file += line + (row % 7 == 0 ? "\r\n" : "\n");
      std::size_t pos = 0;
      for (GenField& f : fields) {
        f.offset += pos;
        pos += f.raw.size() + 1;
      }
      want.push_back(std::move(fields));
    }
    const auto path = write_tmp("csv_split_blocks.csv", file);
    for (const std::size_t chunk : {16u, 33u, 4096u, 65536u}) {
      INFO("delimiter '" << delim << "' chunk " << chunk);
      CsvReader csv(path, delim, chunk);
      std::size_t r = 0;
      int failures = 0;
      while (csv.next_row()) {
        REQUIRE(r < want.size());
        REQUIRE(csv.field_count() == 4);
        for (std::size_t k = 0; k < 4; ++k) {
          const GenField& f = want[r][k];
          const bool good = csv.field(k) == f.text && csv.column(k) == static_cast<long>(f.offset) + 1;
          if (!good && ++failures <= 5) {
            INFO("line " << csv.line() << " field " << k << " raw \"" << f.raw << "\" got \""
                         << csv.field(k) << "\" at column " << csv.column(k) << ", want \""
                         << f.text << "\" at " << f.offset + 1);
            CHECK(good);
          }
        }
        ++r;
      }
      CHECK(failures == 0);
      CHECK(r == want.size());
    }
  }
}

TEST_CASE("csv: field count errors are unchanged by the block split", "[csv]") {
  // Too many / too few fields with the extra delimiter at the block edges.
  for (std::size_t at : {14u, 15u, 16u, 17u, 18u, 30u, 31u, 32u, 33u, 34u}) {
    INFO("at " << at);
    const std::string row(at, '1');
    const auto p = write_tmp("csv_split_count.csv", "a,b\n" + row + ",2,3\n" + row + "\n");
    CsvReader csv(p);
    CHECK(input_error([&] { csv.next_row(); }) ==
          "csv_split_count.csv:2:" + std::to_string(at + 4) +
              ": expected 2 fields as in the header, got 3");
    CHECK(input_error([&] { csv.next_row(); }) ==
          "csv_split_count.csv:3:" + std::to_string(at + 1) +
              ": expected 2 fields as in the header, got 1 (the row ends before column 'b')");
  }
}

TEST_CASE("csv: a header of 10^5 fields is read in one pass (found by fuzzing)", "[csv]") {
  // Regression: header columns were computed per field from the line start,
  // quadratic in the line length (hours for a 1 MiB header of short fields).
  std::string h;
  for (int i = 0; i < 100000; ++i) h += "\xC3\xA9,";  // 2-byte characters
  h += "last\n";
  CsvReader csv(write_tmp("csv_wide_header.csv", h + std::string(100000, ',') + "\n"));
  REQUIRE(csv.header().size() == 100001);
  CHECK(csv.header_column(0) == 1);
  CHECK(csv.header_column(1) == 3);
  CHECK(csv.header_column(100000) == 200001);  // characters, not bytes
  CHECK(csv.header().back() == "last");
}
