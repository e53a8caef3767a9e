// A minimal reader of magcal's default log layout (docs/log-format.md: time_s,
// mag_x..z in µT, heading/pitch/roll in degrees, lat/lon/alt, decimal_year, and
// the body → NED quaternion qw..qz) for the examples. A navigation system has
// these values from its sensors and attitude filter instead. No exceptions
// (the device example includes it): a malformed row ends the log.
#pragma once
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

struct LogRow {
  double time_s, mag_uT[3], heading_deg, pitch_deg, roll_deg, lat_deg, lon_deg, alt_m, decimal_year, q_wxyz[4];
};

/// Every row of the log at @p path (empty if it cannot be read).
inline std::vector<LogRow> read_log(const char* path) {
  std::vector<LogRow> rows;
  std::FILE* f = std::fopen(path, "r");
  if (!f) return rows;
  char line[1024];
  if (!std::fgets(line, sizeof line, f)) line[0] = '\0';  // the header (fixed column order)
  while (std::fgets(line, sizeof line, f)) {
    double v[15];
    char* p = line;
    int n = 0;
    for (; n < 15; ++n) {
      char* end = nullptr;
      v[n] = std::strtod(p, &end);
      if (end == p) break;
      p = *end == ',' ? end + 1 : end;
    }
    if (n < 15) break;
    rows.push_back(LogRow{v[0], {v[1], v[2], v[3]}, v[4], v[5], v[6], v[7], v[8], v[9], v[10], {v[11], v[12], v[13], v[14]}});
  }
  std::fclose(f);
  return rows;
}
