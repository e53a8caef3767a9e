#include "progress.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace magcal::cli {

namespace detail {
std::atomic<ProgressBar*> active_read_progress{nullptr};
}

namespace {

constexpr int bar_cells = 24;
constexpr std::int64_t redraw_interval_ns = 100'000'000;  // at most 10 redraws a second

std::string count_text(double v, ProgressUnit unit, std::string_view item_name) {
  if (unit == ProgressUnit::bytes) return format_bytes(v);
  char b[48];
  std::snprintf(b, sizeof b, "%.0f", v);
  return std::string(b) + " " + std::string(item_name);
}

}  // namespace

std::string format_bytes(double bytes) {
  char b[48];
  if (!(bytes >= 0) || !std::isfinite(bytes)) bytes = 0;
  if (bytes < 1000.0) {
    std::snprintf(b, sizeof b, "%.0f B", bytes);
  } else {
    static const char* const prefix[] = {"kB", "MB", "GB", "TB"};
    int i = 0;
    double v = bytes / 1000.0;
    while (v >= 1000.0 && i < 3) {
      v /= 1000.0;
      ++i;
    }
    std::snprintf(b, sizeof b, v < 10.0 ? "%.2f %s" : "%.1f %s", v, prefix[i]);
  }
  return b;
}

std::string format_progress(std::string_view label, std::uint64_t done, std::uint64_t total, double elapsed_s,
                            ProgressUnit unit, std::string_view item_name) {
  std::string s(label);
  const double d = static_cast<double>(done);
  if (total > 0) {
    const double frac = std::min(1.0, d / static_cast<double>(total));
    const int full = static_cast<int>(std::floor(frac * bar_cells));
    s += " [" + std::string(static_cast<std::size_t>(full), '#') +
         std::string(static_cast<std::size_t>(bar_cells - full), '.') + "]";
    char pct[16];
    std::snprintf(pct, sizeof pct, " %3d%%", static_cast<int>(std::floor(frac * 100.0)));
    s += pct;
    if (unit == ProgressUnit::bytes) {
      s += "  " + format_bytes(d) + " / " + format_bytes(static_cast<double>(total));
    } else {
      char b[64];
      std::snprintf(b, sizeof b, "  %.0f / %.0f ", d, static_cast<double>(total));
      s += b + std::string(item_name);
    }
  } else {
    s += "  " + count_text(d, unit, item_name);
  }
  if (elapsed_s >= 0.05) s += "  " + count_text(d / elapsed_s, unit, item_name) + "/s";
  return s;
}

bool progress_wanted(bool quiet) { return !quiet && ::isatty(STDERR_FILENO) == 1; }

std::uint64_t file_size_bytes(const std::string& path) {
  if (path.empty() || path == "-") return 0;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return 0;
  return static_cast<std::uint64_t>(st.st_size);
}

ProgressBar::ProgressBar(bool enabled, std::string label, std::uint64_t total, ProgressUnit unit,
                         std::string item_name, std::FILE* out)
    : enabled_(enabled),
      label_(std::move(label)),
      item_name_(std::move(item_name)),
      unit_(unit),
      out_(out),
      total_(total),
      start_(std::chrono::steady_clock::now()) {
  // The first draw after 100 ms: a fast run shows nothing at all.
  next_draw_ns_.store(redraw_interval_ns, std::memory_order_relaxed);
}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::maybe_draw() {
  const std::int64_t now_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start_).count();
  if (now_ns < next_draw_ns_.load(std::memory_order_relaxed)) return;
  std::unique_lock<std::mutex> lock(draw_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  next_draw_ns_.store(now_ns + redraw_interval_ns, std::memory_order_relaxed);
  const std::string line = format_progress(label_, done(), total_.load(std::memory_order_relaxed),
                                           static_cast<double>(now_ns) * 1e-9, unit_, item_name_);
  // Pad over the previous, possibly longer, line instead of relying on escapes.
  std::string out = "\r" + line;
  if (line.size() < last_width_) out.append(last_width_ - line.size(), ' ');
  last_width_ = std::max(last_width_, line.size());
  std::fwrite(out.data(), 1, out.size(), out_);
  std::fflush(out_);
  drawn_ = true;
}

void ProgressBar::finish() {
  if (!enabled_) return;
  std::lock_guard<std::mutex> lock(draw_);
  if (finished_) return;
  finished_ = true;
  if (drawn_) {
    const std::string clear = "\r" + std::string(last_width_, ' ') + "\r";
    std::fwrite(clear.data(), 1, clear.size(), out_);
    std::fflush(out_);
  }
}

ReadProgress::ReadProgress(bool quiet, std::string label, std::uint64_t total_bytes)
    : bar_(progress_wanted(quiet), std::move(label), total_bytes) {
  if (!bar_.enabled()) return;
  ProgressBar* expected = nullptr;
  active_ = detail::active_read_progress.compare_exchange_strong(expected, &bar_, std::memory_order_acq_rel);
}

ReadProgress::~ReadProgress() {
  if (active_) detail::active_read_progress.store(nullptr, std::memory_order_release);
  bar_.finish();
}

}  // namespace magcal::cli
