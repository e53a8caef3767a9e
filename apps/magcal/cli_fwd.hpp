#pragma once
// CLI11's classes that the CLI's headers name, declared without <CLI/CLI.hpp>:
// including CLI11 costs a translation unit about 9 s at -O3 (it defines its
// validator objects in every file), so only the files that register options or
// parse include it.
namespace CLI {
class App;
class ParseError;
}  // namespace CLI
