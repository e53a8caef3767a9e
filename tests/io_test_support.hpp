#pragma once
// Helpers for the CLI I/O tests: scratch files in tmp_dir() and the exact text
// of the error a call throws (with the scratch directory left out of paths).
#include "errors.hpp"
#include "test_support.hpp"

#include <fstream>
#include <string>

namespace magcal::test {

/// Writes `content` (bytes as given) to tmp_dir()/name and returns the path.
inline std::string write_tmp(const std::string& name, const std::string& content) {
  const std::string path = (tmp_dir() / name).string();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << content;
  return path;
}

/// Runs f and returns the located message of the cli::InputError it throws, with
/// the tmp_dir() prefix removed; "no error" if it throws nothing.
template <class F> std::string input_error(F&& f) {
  try {
    f();
  } catch (const cli::InputError& e) {
    std::string s = e.located();
    const std::string prefix = tmp_dir().string() + "/";
    if (s.compare(0, prefix.size(), prefix) == 0) s.erase(0, prefix.size());
    return s;
  }
  return "no error";
}

}  // namespace magcal::test
