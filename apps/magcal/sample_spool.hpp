#pragma once
// A temporary binary copy of a log's calibration samples, so that the passes of
// `magcal calibrate` after the first (quality, --robust subsample, --plot) read
// samples back instead of parsing the CSV and pairing it with the model again.
//
// The copy lives in an anonymous temporary file in $TMPDIR (default /tmp),
// created with mkstemp and unlinked at once: it never appears in a directory
// listing after the constructor returns and is freed by the kernel when the
// spool is destroyed or the process dies. Records are fixed-size and keep every
// field of Sample<double> at full double precision, so a sample read back is
// bit-identical to the one written. Memory is one I/O buffer, whatever the log
// size (the file's pages are the kernel's page cache, not the process's RSS).
#include <magcal/sample.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace magcal::cli {

/// Sequential spool of Sample<double> in an unlinked temporary file (see file comment).
/// Use: add() every sample, then rewind() and next() until false; rewind() again
/// for a further pass. Not thread-safe, except that different Range objects may
/// be read at once on different threads.
class SampleSpool {
 public:
  /// Bytes per record on disk (12 doubles: time, mag_raw_uT, q_nb w x y z, field_ned_uT, flags).
  static constexpr std::size_t record_bytes = 12 * sizeof(double);

  /// Creates the temporary file.
  /// @param what the log the samples come from (named in error messages)
  /// @throws CliError(exit_io) when no temporary file can be created in $TMPDIR.
  explicit SampleSpool(std::string what);
  ~SampleSpool();
  SampleSpool(const SampleSpool&) = delete;
  SampleSpool& operator=(const SampleSpool&) = delete;

  /// Appends a sample (buffered). Precondition: no end_writing() or rewind() yet
  /// (else CliError(exit_io)).
  /// @throws CliError(exit_io) when the temporary file cannot be written (e.g. no space).
  void add(const Sample<double>& s) {
    if (buf_.size() - pos_ < record_bytes) flush();
    encode(s, buf_.data() + pos_);
    pos_ += record_bytes;
    ++count_;
  }

  /// Ends writing: writes the buffered samples (later calls do nothing).
  /// @throws CliError(exit_io) when they cannot be written.
  void end_writing();
  /// Ends writing (first call) and positions the reader at the first sample.
  /// @throws CliError(exit_io) when the buffered samples cannot be written.
  void rewind();

  /// Reads the next sample after rewind(). @return false after the last one.
  /// @throws CliError(exit_io) on a read error or a short file.
  bool next(Sample<double>& s) { return reader_ && reader_->next(s); }

  /// Samples added.
  std::uint64_t size() const { return count_; }

  /// An independent reader of samples [first, first + count) (positional reads,
  /// its own buffer): several ranges may be read at once on different threads.
  /// Preconditions: end_writing() or rewind() was called; first + count ≤ size();
  /// the spool outlives the range.
  class Range {
   public:
    /// Reads the next sample of the range. @return false after its last one.
    /// @throws CliError(exit_io) on a read error or a short file.
    bool next(Sample<double>& s) {
      if (read_ == count_) return false;
      if (pos_ == end_) fill();
      decode(buf_.data() + pos_, s);
      pos_ += record_bytes;
      ++read_;
      return true;
    }

   private:
    friend class SampleSpool;
    Range(const SampleSpool& spool, std::uint64_t first, std::uint64_t count);
    void fill();
    const SampleSpool* spool_;
    std::vector<unsigned char> buf_;
    std::size_t pos_{0}, end_{0};
    std::uint64_t first_, count_, read_{0};
  };
  /// The reader of samples [first, first + count) (see Range).
  Range range(std::uint64_t first, std::uint64_t count) const { return Range(*this, first, count); }

 private:
  static void encode(const Sample<double>& s, unsigned char* p);
  static void decode(const unsigned char* p, Sample<double>& s);
  void flush();
  [[noreturn]] void fail(const std::string& what, int err) const;

  std::string what_;
  int fd_{-1};
  std::vector<unsigned char> buf_;  // the write buffer (freed by end_writing)
  std::size_t pos_{0};
  std::uint64_t count_{0};
  std::optional<Range> reader_;  // next(): the whole spool, from rewind()
  bool writing_{true};
};

}  // namespace magcal::cli
