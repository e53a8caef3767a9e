#pragma once
// A progress bar on stderr for long runs (calibrate, heading, monitor, import,
// field --input): done / total, percent, rate. Drawn only when stderr is a
// terminal and --quiet was not given, at most 10 times a second, and the line is
// cleared at the end, so redirected stderr never sees a progress byte.
//
// Bytes are counted where they are read: CsvReader reports every chunk through
// count_bytes_read(), which adds them to the ReadProgress of the running command
// (one atomic load when there is none, i.e. no cost when disabled).
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>
#include <string_view>

namespace magcal::cli {

/// What a progress count counts.
enum class ProgressUnit {
  bytes,  ///< printed as B / kB / MB / GB (powers of 1000), rate per second
  items,  ///< plain numbers followed by the item name (e.g. "points")
};

/// One progress line (no carriage return, no newline), e.g.
///   "calibrate [#########...............]  37%  22.1 MB / 60.0 MB  85.3 MB/s"
///   "field [##########..........]  50%  5000 / 10000 points  4100 points/s"
/// When `total` is 0 (unknown, e.g. standard input) the bar and percent are left
/// out: "monitor  22.1 MB  85.3 MB/s". done > total shows 100 %. The rate is
/// left out while elapsed_s < 0.05 (not yet meaningful).
/// @param item_name the unit name for ProgressUnit::items ("points", "rows").
std::string format_progress(std::string_view label, std::uint64_t done, std::uint64_t total, double elapsed_s,
                            ProgressUnit unit = ProgressUnit::bytes, std::string_view item_name = "items");

/// A byte count with a decimal prefix: "812 B", "22.1 kB", "1.50 MB", "3.20 GB".
std::string format_bytes(double bytes);

/// True when a progress bar should be drawn: not `quiet`, and stderr is a terminal.
bool progress_wanted(bool quiet);

/// The size of a regular file (bytes), 0 for "-", a pipe or an unreadable path.
std::uint64_t file_size_bytes(const std::string& path);

/// A progress bar drawn on a stream (stderr). Thread-safe: add() may be called
/// from several threads; drawing is serialised and throttled to every 100 ms.
class ProgressBar {
 public:
  /// @param enabled false: every call is a no-op (nothing is ever written)
  /// @param total expected count (0: unknown)
  ProgressBar(bool enabled, std::string label, std::uint64_t total, ProgressUnit unit = ProgressUnit::bytes,
              std::string item_name = "items", std::FILE* out = stderr);
  /// Calls finish().
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  /// Adds `n` to the count and redraws if 100 ms passed since the last draw.
  void add(std::uint64_t n) {
    if (!enabled_) return;
    done_.fetch_add(n, std::memory_order_relaxed);
    maybe_draw();
  }
  /// Raises the expected total (e.g. when a further pass over a file starts).
  void add_total(std::uint64_t n) { total_.fetch_add(n, std::memory_order_relaxed); }
  /// Clears the line if anything was drawn; later calls draw nothing. Idempotent.
  void finish();
  /// The count so far.
  std::uint64_t done() const { return done_.load(std::memory_order_relaxed); }
  bool enabled() const { return enabled_; }

 private:
  void maybe_draw();
  bool enabled_;
  std::string label_, item_name_;
  ProgressUnit unit_;
  std::FILE* out_;
  std::atomic<std::uint64_t> done_{0}, total_{0};
  std::chrono::steady_clock::time_point start_;
  std::atomic<std::int64_t> next_draw_ns_{0};
  std::mutex draw_;
  bool drawn_{false}, finished_{false};
  std::size_t last_width_{0};
};

/// While alive, every byte any CsvReader reads (any thread) is added to a
/// progress bar labelled `label` with the expected `total_bytes` (e.g. the log's
/// size times the number of passes; 0: unknown). Only one is active at a time
/// (a nested one is ignored). Disabled (no bar, no cost) when progress_wanted(quiet)
/// is false.
class ReadProgress {
 public:
  ReadProgress(bool quiet, std::string label, std::uint64_t total_bytes);
  /// Clears the line and deactivates.
  ~ReadProgress();
  ReadProgress(const ReadProgress&) = delete;
  ReadProgress& operator=(const ReadProgress&) = delete;
  /// The bar (for add_total() when a further pass is decided later).
  ProgressBar& bar() { return bar_; }

 private:
  ProgressBar bar_;
  bool active_{false};
};

namespace detail {
extern std::atomic<ProgressBar*> active_read_progress;
}

/// Adds bytes read to the active ReadProgress, if any (called by CsvReader).
inline void count_bytes_read(std::size_t n) {
  if (ProgressBar* p = detail::active_read_progress.load(std::memory_order_acquire)) p->add(n);
}

}  // namespace magcal::cli
