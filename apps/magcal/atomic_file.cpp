#include "atomic_file.hpp"

#include "errors.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace magcal::cli {

namespace {
std::string errno_text() { return std::strerror(errno); }
}  // namespace

AtomicOutputFile::AtomicOutputFile(std::string path) : path_(std::move(path)) {
  std::vector<char> tmpl(path_.begin(), path_.end());
  const char suffix[] = ".tmp.XXXXXX";
  tmpl.insert(tmpl.end(), suffix, suffix + sizeof(suffix));  // includes the NUL
  fd_ = ::mkstemp(tmpl.data());
  if (fd_ < 0) throw CliError(exit_io, "cannot create a temporary file for " + path_ + ": " + errno_text());
  tmp_path_ = tmpl.data();
  // mkstemp creates 0600; use the usual 0666 & ~umask for an output file.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::fchmod(fd_, static_cast<mode_t>(0666 & ~mask));
}

AtomicOutputFile::~AtomicOutputFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_ && !tmp_path_.empty()) ::unlink(tmp_path_.c_str());
}

void AtomicOutputFile::write(const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd_, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw CliError(exit_io, "cannot write " + path_ + ": " + errno_text());
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
}

void AtomicOutputFile::commit() {
  if (::fsync(fd_) != 0) throw CliError(exit_io, "cannot write " + path_ + ": " + errno_text());
  const int rc = ::close(fd_);
  fd_ = -1;
  if (rc != 0) throw CliError(exit_io, "cannot write " + path_ + ": " + errno_text());
  if (std::rename(tmp_path_.c_str(), path_.c_str()) != 0)
    throw CliError(exit_io, "cannot rename " + tmp_path_ + " to " + path_ + ": " + errno_text());
  committed_ = true;
}

void write_file_atomically(const std::string& path, const std::string& contents) {
  AtomicOutputFile f(path);
  f.write(contents);
  f.commit();
}

}  // namespace magcal::cli
