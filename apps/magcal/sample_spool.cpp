#include "sample_spool.hpp"

#include "errors.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <unistd.h>

namespace magcal::cli {

namespace {

/// I/O buffer: a whole number of records, about 1 MiB.
constexpr std::size_t buffer_records = 10922;

}  // namespace

SampleSpool::SampleSpool(std::string what) : what_(std::move(what)), buf_(buffer_records * record_bytes) {
  const char* env = std::getenv("TMPDIR");
  std::string dir = env && *env ? env : "/tmp";
  std::string path = dir + "/magcal-spool-XXXXXX";
  std::vector<char> name(path.begin(), path.end());
  name.push_back('\0');
  fd_ = ::mkstemp(name.data());
  if (fd_ < 0) fail("cannot create a temporary file in " + dir + " (set TMPDIR to a writable directory)", errno);
  // Unlinked at once: nothing is left behind, whatever happens next.
  ::unlink(name.data());
}

SampleSpool::~SampleSpool() {
  if (fd_ >= 0) ::close(fd_);
}

void SampleSpool::fail(const std::string& what, int err) const {
  throw CliError(exit_io, what_ + ": temporary sample copy: " + what + (err ? std::string(": ") + std::strerror(err) : ""));
}

void SampleSpool::encode(const Sample<double>& s, unsigned char* p) {
  const double v[12] = {s.time_s,     s.mag_raw_uT.x(),   s.mag_raw_uT.y(),   s.mag_raw_uT.z(),
                        s.q_nb.w(),   s.q_nb.x(),      s.q_nb.y(),      s.q_nb.z(),
                        s.field_ned_uT.x(), s.field_ned_uT.y(), s.field_ned_uT.z(), s.has_reference_heading ? 1.0 : 0.0};
  std::memcpy(p, v, sizeof v);
}

void SampleSpool::decode(const unsigned char* p, Sample<double>& s) {
  double v[12];
  std::memcpy(v, p, sizeof v);
  s.time_s = v[0];
  s.mag_raw_uT = Eigen::Vector3d(v[1], v[2], v[3]);
  s.q_nb = Eigen::Quaterniond(v[4], v[5], v[6], v[7]);
  s.field_ned_uT = Eigen::Vector3d(v[8], v[9], v[10]);
  s.has_reference_heading = v[11] != 0.0;
}

void SampleSpool::flush() {
  if (!writing_) fail("add() after the end of writing", 0);  // the write buffer is gone
  std::size_t done = 0;
  while (done < pos_) {
    const ssize_t n = ::write(fd_, buf_.data() + done, pos_ - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail("cannot write (" + std::to_string(count_) + " samples so far; is $TMPDIR full?)", n < 0 ? errno : ENOSPC);
    done += static_cast<std::size_t>(n);
  }
  pos_ = 0;
}

void SampleSpool::end_writing() {
  if (writing_) {
    flush();
    writing_ = false;
    std::vector<unsigned char>().swap(buf_);  // reading uses each Range's own buffer
  }
}

void SampleSpool::rewind() {
  end_writing();
  reader_.reset();
  reader_.emplace(range(0, count_));
}

SampleSpool::Range::Range(const SampleSpool& spool, std::uint64_t first, std::uint64_t count)
    : spool_(&spool), first_(first), count_(count) {
  if (spool.writing_ || first > spool.count_ || count > spool.count_ - first)
    spool.fail("range [" + std::to_string(first) + ", " + std::to_string(first + count) + ") of " +
                   std::to_string(spool.count_) + " samples" + (spool.writing_ ? " read before the end of writing" : ""),
               0);
  buf_.resize(static_cast<std::size_t>(std::min<std::uint64_t>(count, buffer_records)) * record_bytes);
}

void SampleSpool::Range::fill() {
  const std::uint64_t left = count_ - read_;
  const std::size_t want = static_cast<std::size_t>(std::min<std::uint64_t>(left, buffer_records)) * record_bytes;
  const std::uint64_t offset = (first_ + read_) * record_bytes;
  std::size_t got = 0;
  while (got < want) {
    const ssize_t n = ::pread(spool_->fd_, buf_.data() + got, want - got, static_cast<off_t>(offset + got));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) spool_->fail("cannot read back", errno);
    if (n == 0)
      spool_->fail("shorter than written (sample " + std::to_string(first_ + read_) + " of " +
                       std::to_string(spool_->count_) + ")",
                   0);
    got += static_cast<std::size_t>(n);
  }
  pos_ = 0;
  end_ = got;
}

}  // namespace magcal::cli
