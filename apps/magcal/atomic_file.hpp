#pragma once
// Output files that appear whole or not at all: data is written to a temporary
// file in the destination's directory and renamed over the destination on
// commit(). A file that is never committed is removed, so a failure part-way
// leaves nothing behind.
#include <string>

namespace magcal::cli {

/// A file written atomically (temp file in the same directory + rename).
/// @throws CliError(exit_io, ...) when the temporary file cannot be created,
///   written, or renamed.
class AtomicOutputFile {
 public:
  /// Creates `<path>.tmp.XXXXXX` next to @p path.
  explicit AtomicOutputFile(std::string path);
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;
  /// Removes the temporary file unless commit() succeeded.
  ~AtomicOutputFile();
  /// Appends bytes to the temporary file.
  void write(const char* data, std::size_t size);
  void write(const std::string& text) { write(text.data(), text.size()); }
  /// Flushes, syncs and renames the temporary file to the destination.
  void commit();
  /// The destination path.
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::string tmp_path_;
  int fd_{-1};
  bool committed_{false};
};

/// Writes @p contents to @p path atomically (see AtomicOutputFile).
void write_file_atomically(const std::string& path, const std::string& contents);

}  // namespace magcal::cli
