#pragma once
// Where the CLI looks for magnetic model files by default. The library itself
// never guesses: it is given the directories explicitly.
#include <string>
#include <vector>

namespace magcal::cli {

/// The default model directories, in search order:
///  1. <prefix>/share/magcal/magnetic, found relative to the running executable
///     (<prefix>/bin/magcal), so an installed tree works wherever it is moved;
///  2. the source tree's data/magnetic, for binaries run from the build tree.
/// Only directories that exist are returned.
std::vector<std::string> default_model_dirs();

}  // namespace magcal::cli
