// The progress bar (apps/magcal/progress.hpp): the line format, and that a bar
// writes nothing when disabled or when the run is shorter than the first redraw.
#include "progress.hpp"

#include <catch2/catch.hpp>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

using namespace magcal::cli;

namespace {

std::string contents(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string s;
  char b[4096];
  std::size_t n;
  while ((n = std::fread(b, 1, sizeof b, f)) > 0) s.append(b, n);
  return s;
}

}  // namespace

TEST_CASE("format_bytes: decimal prefixes", "[progress]") {
  CHECK(format_bytes(0) == "0 B");
  CHECK(format_bytes(812) == "812 B");
  CHECK(format_bytes(1500) == "1.50 kB");
  CHECK(format_bytes(22100) == "22.1 kB");
  CHECK(format_bytes(60e6) == "60.0 MB");
  CHECK(format_bytes(3.2e9) == "3.20 GB");
  CHECK(format_bytes(-5) == "0 B");
}

TEST_CASE("format_progress: bar, percent, done and total, rate", "[progress]") {
  CHECK(format_progress("calibrate", 500000, 1000000, 2.0) ==
        "calibrate [############............]  50%  500.0 kB / 1.00 MB  250.0 kB/s");
  CHECK(format_progress("heading", 0, 1000000, 0.0) == "heading [........................]   0%  0 B / 1.00 MB");
  // More than announced (a file that grew): 100 %, full bar.
  CHECK(format_progress("x", 3000, 1000, 1.0) == "x [########################] 100%  3.00 kB / 1.00 kB  3.00 kB/s");
  // Unknown total (standard input): no bar, no percent.
  CHECK(format_progress("monitor", 1500, 0, 0.0) == "monitor  1.50 kB");
  CHECK(format_progress("monitor", 1500, 0, 1.0) == "monitor  1.50 kB  1.50 kB/s");
  CHECK(format_progress("field", 5000, 10000, 1.0, ProgressUnit::items, "points") ==
        "field [############............]  50%  5000 / 10000 points  5000 points/s");
  CHECK(format_progress("field", 7, 0, 0.0, ProgressUnit::items, "points") == "field  7 points");
}

TEST_CASE("ProgressBar: disabled writes nothing, a short run writes nothing", "[progress]") {
  std::FILE* f = std::tmpfile();
  REQUIRE(f);
  {
    ProgressBar off(false, "x", 100, ProgressUnit::bytes, "items", f);
    for (int i = 0; i < 1000; ++i) off.add(1);
    off.finish();
  }
  CHECK(contents(f).empty());
  {
    // The first redraw is 100 ms after the start: an instant run shows nothing.
    ProgressBar on(true, "x", 100, ProgressUnit::bytes, "items", f);
    on.add(50);
  }
  CHECK(contents(f).empty());
  std::fclose(f);
}

TEST_CASE("ProgressBar: draws after 100 ms and clears its line at the end", "[progress]") {
  std::FILE* f = std::tmpfile();
  REQUIRE(f);
  {
    ProgressBar bar(true, "calibrate", 1000, ProgressUnit::bytes, "items", f);
    bar.add(100);
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    bar.add(400);  // drawn: 150 ms > 100 ms
    bar.add(1);    // not drawn: within 100 ms of the last draw
    bar.finish();
    bar.finish();  // idempotent
  }
  const std::string s = contents(f);
  INFO(s);
  REQUIRE(s.rfind("\rcalibrate [############............]  50%  500 B / 1.00 kB", 0) == 0);
  CHECK(s.find("501 B") == std::string::npos);
  // The end: carriage return, blanks over the whole line, carriage return.
  const std::size_t first_line = s.find('\r', 1);
  REQUIRE(first_line != std::string::npos);
  const std::string clear = s.substr(first_line);
  CHECK(clear == "\r" + std::string(first_line - 1, ' ') + "\r");
  CHECK(s.find('\n') == std::string::npos);
  std::fclose(f);
}

TEST_CASE("ReadProgress: off when stderr is not a terminal or --quiet", "[progress]") {
  // ctest runs the tests with stderr redirected, so this checks the gate itself:
  // no bar becomes active, so bytes counted go nowhere.
  ReadProgress quiet(true, "x", 100);
  CHECK_FALSE(quiet.bar().enabled());
  count_bytes_read(10);
  CHECK(quiet.bar().done() == 0);
  CHECK_FALSE(progress_wanted(true));
  CHECK(file_size_bytes("-") == 0);
  CHECK(file_size_bytes("/nonexistent/file") == 0);
}
