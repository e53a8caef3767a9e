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
