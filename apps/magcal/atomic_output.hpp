#pragma once
// All-or-nothing output files: a command that fails never leaves a half-written
// result, and an existing output file stays untouched until the new one is complete.
#include <memory>
#include <ostream>
#include <string>
#include <string_view>

namespace magcal::cli {

/// Writes into a temporary file next to the destination (same directory, so the
/// final rename is atomic), named ".NAME.magcal-tmp-XXXXXX". commit() flushes,
/// fsyncs, renames it over the destination and fsyncs the directory. Destroying
/// the object without commit() removes the temporary file, leaving any existing
/// destination as it was. The new file gets the existing destination's
/// permission bits, or 0666 minus the umask for a new one.
///
/// The path "-" means standard output: written directly (there is nothing to
/// replace), commit() flushes it.
///
/// Errors throw CliError(exit_io, "cannot write FILE: reason"). A process killed
/// by a signal may leave the temporary file behind, never a partial destination.
class AtomicOutputFile {
 public:
  /// Creates the temporary file. @throws CliError(exit_io, ...) if it cannot be
  /// created (missing directory, no permission, destination is a directory).
  explicit AtomicOutputFile(std::string path);
  /// Removes the temporary file unless commit() succeeded. Never throws.
  ~AtomicOutputFile();
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

  /// The stream to write to (buffered). A write error is reported by commit().
  std::ostream& stream();
  /// Appends bytes. @throws CliError(exit_io, ...) on a write error.
  void write(std::string_view data);
  /// Makes the output visible at the destination. Call once, after the last write.
  /// @throws CliError(exit_io, ...) on any write, fsync or rename error (the
  ///   temporary file is then removed and the destination left as it was).
  void commit();

  /// The destination path.
  const std::string& path() const { return path_; }
  /// The temporary file's path (empty for "-"); for tests and messages.
  const std::string& temp_path() const { return temp_; }

 private:
  class Buf;
  [[noreturn]] void fail(const std::string& reason);
  void discard() noexcept;
  std::string path_;
  std::string temp_;
  int fd_{-1};
  bool committed_{false};
  std::unique_ptr<Buf> buf_;
  std::unique_ptr<std::ostream> os_;
};

/// Writes `content` to `path` atomically (AtomicOutputFile + commit()).
/// @throws CliError(exit_io, "cannot write FILE: reason").
void write_file_atomically(const std::string& path, std::string_view content);

}  // namespace magcal::cli
