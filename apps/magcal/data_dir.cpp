#include "data_dir.hpp"

#include <filesystem>
#include <system_error>

namespace magcal::cli {

std::vector<std::string> default_model_dirs() {
  namespace fs = std::filesystem;
  std::vector<std::string> dirs;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / MAGCAL_RELATIVE_DATA_DIR / "magnetic";
    if (fs::is_directory(installed, ec)) dirs.push_back(installed.string());
  }
  const fs::path source = fs::path(MAGCAL_SOURCE_DATA_DIR) / "magnetic";
  if (fs::is_directory(source, ec) && (dirs.empty() || fs::path(dirs.front()) != source))
    dirs.push_back(source.string());
  return dirs;
}

}  // namespace magcal::cli
