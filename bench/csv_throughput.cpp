// Throughput and peak memory of the CLI's CSV/log readers on a generated numeric
// log. Built and run by scripts/bench_csv.sh (not part of the test suite):
//     scripts/bench_csv.sh [MB]
// Prints one table row per reader: MB/s and the process's peak RSS, which must
// not grow with the file (the readers stream in 64 KiB chunks).
#include "csv_reader.hpp"
#include "log_reader.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <sys/resource.h>

using namespace magcal::cli;

// CPU seconds of this process (user + system): robust on a shared, loaded machine.
static double cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

static long peak_rss_kib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

int main(int argc, char** argv) {
  const double mb = argc > 1 ? std::atof(argv[1]) : 200.0;
  const std::string path = argc > 2 ? argv[2] : "/tmp/magcal_bench_log.csv";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) return 1;
    std::fputs("time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,"
               "decimal_year\n", f);
    long bytes = 0;
    for (long i = 0; bytes < static_cast<long>(mb * 1e6); ++i) {
      char row[256];
      const auto d = [i](long m, long off = 0) { return static_cast<double>(i % m - off); };
      const int n = std::snprintf(row, sizeof row,
                                  "%.3f,%.4f,%.4f,%.4f,%.3f,%.3f,%.3f,51.0791234,-114.1312345,"
                                  "1103.25,2026.4147\n",
                                  static_cast<double>(i) * 0.01, 20.0 + d(1000) * 0.0137,
                                  -3.5 + d(777) * 0.011, 45.25 - d(555) * 0.009, d(36000) * 0.01,
                                  d(2000, 1000) * 0.005, d(3000, 1500) * 0.004);
      std::fwrite(row, 1, static_cast<std::size_t>(n), f);
      bytes += n;
    }
    std::fclose(f);
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  std::fseek(f, 0, SEEK_END);
  const double size_mb = static_cast<double>(std::ftell(f)) / 1e6;
  std::fclose(f);

  std::printf("| reader | file MB | rows | wall s | CPU s | MB/s (CPU) | peak RSS MiB |\n"
              "|---|---|---|---|---|---|---|\n");
  {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_s();
    CsvReader csv(path);
    double sum = 0;
    const std::size_t n = csv.header().size();
    while (csv.next_row())
      for (std::size_t i = 0; i < n; ++i) sum += csv.number(i, "x");
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double c = cpu_s() - c0;
    std::printf("| CsvReader (split + number() on every field) | %.0f | %ld | %.2f | %.2f | %.0f | %.1f |\n",
                size_mb, csv.rows(), s, c, size_mb / c, static_cast<double>(peak_rss_kib()) / 1024.0);
    if (sum == 0.123) std::puts("");
  }
  {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_s();
    LogReader log(path, LogOptions());
    LogRecord r;
    double sum = 0;
    while (log.next(r)) sum += r.mag_uT.x() + r.q_nb.w();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double c = cpu_s() - c0;
    std::printf("| LogReader (validated records, Euler to quaternion) | %.0f | %ld | %.2f | %.2f | %.0f | %.1f |\n",
                size_mb, log.summary().records, s, c, size_mb / c, static_cast<double>(peak_rss_kib()) / 1024.0);
    if (sum == 0.123) std::puts("");
  }
  std::remove(path.c_str());
  return 0;
}
