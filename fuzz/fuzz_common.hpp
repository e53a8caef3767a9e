#pragma once
// Shared helpers of the libFuzzer targets: the input as an anonymous in-memory
// file (memfd), so the readers run their real path-and-read(2) code.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace magcal::fuzz {

/// Reports a violated property and aborts (libFuzzer saves the input as a crash).
[[noreturn]] inline void die(const std::string& what) {
  std::fprintf(stderr, "magcal fuzz: property violated: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

/// An anonymous file holding the fuzzer's bytes; path() is "/proc/self/fd/N".
class MemFile {
 public:
  MemFile(const std::uint8_t* data, std::size_t size) {
    fd_ = memfd_create("magcal_fuzz", MFD_CLOEXEC);
    if (fd_ < 0) die("memfd_create failed");
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = ::write(fd_, data + done, size - done);
      if (n <= 0) die("write to memfd failed");
      done += static_cast<std::size_t>(n);
    }
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  ~MemFile() { ::close(fd_); }
  MemFile(const MemFile&) = delete;
  MemFile& operator=(const MemFile&) = delete;
  /// A path that opens a fresh description of the file, reading from offset 0.
  const std::string& path() const { return path_; }

 private:
  int fd_{-1};
  std::string path_;
};


}  // namespace magcal::fuzz
