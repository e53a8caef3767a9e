#include "atomic_output.hpp"

#include "errors.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <streambuf>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace magcal::cli {

namespace {

bool write_all(int fd, const char* p, std::size_t n, int& err) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      err = errno;
      return false;
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

std::string dir_of(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

std::string base_of(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

/// A buffered streambuf over a file descriptor that remembers the first error.
class AtomicOutputFile::Buf : public std::streambuf {
 public:
  explicit Buf(int fd) : fd_(fd), buf_(64 * 1024) { setp(buf_.data(), buf_.data() + buf_.size()); }
  int error() const { return err_; }
  bool flush_all() { return sync() == 0; }

 protected:
  int_type overflow(int_type ch) override {
    if (sync() != 0) return traits_type::eof();
    if (!traits_type::eq_int_type(ch, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(ch);
      pbump(1);
    }
    return traits_type::not_eof(ch);
  }
  int sync() override {
    if (err_) return -1;
    const std::size_t n = static_cast<std::size_t>(pptr() - pbase());
    if (n && !write_all(fd_, pbase(), n, err_)) return -1;
    setp(buf_.data(), buf_.data() + buf_.size());
    return 0;
  }

 private:
  int fd_;
  int err_{0};
  std::vector<char> buf_;
};

AtomicOutputFile::AtomicOutputFile(std::string path) : path_(std::move(path)) {
  if (path_.empty()) throw CliError(exit_io, "cannot write an output file with an empty name");
  if (path_ == "-") {
    fd_ = STDOUT_FILENO;
  } else {
    struct stat st {};
    mode_t mode = 0;
    if (::stat(path_.c_str(), &st) == 0) {
      if (S_ISDIR(st.st_mode)) fail("it is a directory");
      mode = st.st_mode & 07777;
    } else {
      const mode_t mask = ::umask(0);
      ::umask(mask);
      mode = 0666 & ~mask;
    }
    std::string tmpl = dir_of(path_) + "/." + base_of(path_) + ".magcal-tmp-XXXXXX";
    std::vector<char> name(tmpl.begin(), tmpl.end());
    name.push_back('\0');
    fd_ = ::mkstemp(name.data());
    if (fd_ < 0) fail(std::string("cannot create a temporary file in '") + dir_of(path_) +
                      "': " + std::strerror(errno));
    temp_ = name.data();
    if (::fchmod(fd_, mode) != 0) {
      const int e = errno;
      discard();
      fail(std::strerror(e));
    }
  }
  buf_ = std::make_unique<Buf>(fd_);
  os_ = std::make_unique<std::ostream>(buf_.get());
}

AtomicOutputFile::~AtomicOutputFile() {
  if (!committed_) discard();
}

void AtomicOutputFile::discard() noexcept {
  if (path_ == "-") return;
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (!temp_.empty()) {
    ::unlink(temp_.c_str());
    temp_.clear();
  }
}

void AtomicOutputFile::fail(const std::string& reason) {
  throw CliError(exit_io, "cannot write " + path_ + ": " + reason);
}

std::ostream& AtomicOutputFile::stream() { return *os_; }

void AtomicOutputFile::write(std::string_view data) {
  if (committed_) fail("already committed");
  os_->write(data.data(), static_cast<std::streamsize>(data.size()));
  if (!*os_ || buf_->error()) {
    const int e = buf_->error();
    discard();
    fail(e ? std::strerror(e) : "write failed");
  }
}

void AtomicOutputFile::commit() {
  if (committed_) return;
  os_->flush();
  if (!*os_ || buf_->error() || !buf_->flush_all()) {
    const int e = buf_->error();
    discard();
    fail(e ? std::strerror(e) : "write failed");
  }
  if (path_ == "-") {
    committed_ = true;
    return;
  }
  if (::fsync(fd_) != 0) {
    const int e = errno;
    discard();
    fail(std::string("fsync: ") + std::strerror(e));
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    const int e = errno;
    discard();
    fail(std::strerror(e));
  }
  if (::rename(temp_.c_str(), path_.c_str()) != 0) {
    const int e = errno;
    discard();
    fail(std::strerror(e));
  }
  temp_.clear();
  committed_ = true;
  // Make the rename itself durable; failure here does not undo the new file.
  const int dfd = ::open(dir_of(path_).c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
}

void write_file_atomically(const std::string& path, std::string_view content) {
  AtomicOutputFile out(path);
  out.write(content);
  out.commit();
}

}  // namespace magcal::cli
