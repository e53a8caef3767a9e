#pragma once
// Shared helpers for the tests: per-scalar tolerances (as Sophus does), paths,
// and a skip helper for tests that need ../shared.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace magcal::test {

/// Tolerance for "exact" math in a scalar type: 1e-10 for double, 1e-4 for float.
template <class Scalar> constexpr Scalar tol() { return Scalar(1e-10); }
template <> constexpr float tol<float>() { return 1e-4f; }

/// The project source directory.
inline std::filesystem::path source_dir() { return MAGCAL_SOURCE_DIR; }

/// ../shared next to the checkout, or empty if absent (a user's fresh clone).
inline std::filesystem::path shared_dir() {
  std::filesystem::path p = MAGCAL_SHARED_DIR;
  return std::filesystem::is_directory(p) ? p : std::filesystem::path();
}

/// The bundled model files (data/magnetic).
inline std::string model_dir() { return (source_dir() / "data" / "magnetic").string(); }

/// The bundled sample log (data/samples/dangling_walk.csv).
inline std::string sample_log() { return (source_dir() / "data/samples/dangling_walk.csv").string(); }

/// How often `what` occurs in `s` (overlapping occurrences counted).
inline std::size_t count_of(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

/// A scratch directory inside the build tree.
inline std::filesystem::path tmp_dir() { return MAGCAL_TEST_TMP_DIR; }

/// The whole file as bytes ("" if it cannot be read).
inline std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace magcal::test

/// Skips the current test with a clear message when ../shared is absent.
#define MAGCAL_REQUIRE_SHARED()                                                        \
  do {                                                                                 \
    if (magcal::test::shared_dir().empty()) {                                          \
      WARN("SKIPPED: ../shared is absent (" MAGCAL_SHARED_DIR "); this test needs it"); \
      return;                                                                          \
    }                                                                                  \
  } while (0)
