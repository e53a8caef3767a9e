#include "atomic_output.hpp"
#include "io_test_support.hpp"

#include <filesystem>
#include <stdexcept>

using namespace magcal::cli;
using magcal::test::slurp;
using magcal::test::tmp_dir;
using magcal::test::write_tmp;
namespace fs = std::filesystem;

namespace {

/// Temporary files of ours left in a directory.
int leftover_temps(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".magcal-tmp-") != std::string::npos) ++n;
  return n;
}

std::string cli_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const CliError& e) {
    CHECK(e.exit_code == exit_io);
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("atomic output: commit replaces the destination", "[atomic]") {
  const fs::path dir = tmp_dir() / "atomic_commit";
  fs::create_directories(dir);
  const std::string dest = (dir / "out.json").string();
  write_tmp("atomic_commit/out.json", "old\n");
  {
    AtomicOutputFile out(dest);
    CHECK(fs::exists(out.temp_path()));
    out.stream() << "new " << 42 << "\n";
    out.write("more\n");
    CHECK(slurp(dest) == "old\n");  // nothing visible before commit
    out.commit();
  }
  CHECK(slurp(dest) == "new 42\nmore\n");
  CHECK(leftover_temps(dir) == 0);
}

TEST_CASE("atomic output: a failed command leaves the old file untouched", "[atomic]") {
  const fs::path dir = tmp_dir() / "atomic_fail";
  fs::create_directories(dir);
  const std::string dest = (dir / "params.json").string();
  write_tmp("atomic_fail/params.json", "{\"old\": true}\n");
  try {
    AtomicOutputFile out(dest);
    out.stream() << std::string(200000, 'x');  // more than one buffer reaches the temp file
    throw std::runtime_error("calibration rejected");
  } catch (const std::runtime_error&) {
  }
  CHECK(slurp(dest) == "{\"old\": true}\n");
  CHECK(leftover_temps(dir) == 0);
  // A new destination is not created either.
  { AtomicOutputFile out((dir / "new.json").string()); out.write("partial"); }
  CHECK_FALSE(fs::exists(dir / "new.json"));
  CHECK(leftover_temps(dir) == 0);
}

TEST_CASE("atomic output: errors name the file and the reason", "[atomic]") {
  const std::string missing_dir = (tmp_dir() / "no_such_dir" / "out.json").string();
  CHECK(cli_error([&] { AtomicOutputFile out(missing_dir); }) ==
        "cannot write " + missing_dir + ": cannot create a temporary file in '" +
            (tmp_dir() / "no_such_dir").string() + "': No such file or directory");
  const fs::path d = tmp_dir() / "atomic_is_dir";
  fs::create_directories(d);
  CHECK(cli_error([&] { AtomicOutputFile out(d.string()); }) ==
        "cannot write " + d.string() + ": it is a directory");
  CHECK(cli_error([&] { write_file_atomically("", "x"); }) ==
        "cannot write an output file with an empty name");
}

TEST_CASE("atomic output: keeps the destination's permissions", "[atomic]") {
  const fs::path dir = tmp_dir() / "atomic_perm";
  fs::create_directories(dir);
  const std::string dest = (dir / "out.csv").string();
  write_tmp("atomic_perm/out.csv", "a\n");
  fs::permissions(dest, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  write_file_atomically(dest, "b\n");
  CHECK(slurp(dest) == "b\n");
  CHECK(fs::status(dest).permissions() ==
        (fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read));
}
