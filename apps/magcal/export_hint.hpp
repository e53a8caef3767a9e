#pragma once
// Inputs that are not magcal logs but an export `magcal import` converts
// (docs/import.md): recognised so that calibrate, heading and monitor give one
// "convert it with magcal import --preset px4 ..." error instead of one
// "missing column" per magcal column.
#include <string>
#include <vector>

namespace magcal::cli {

/// If `header` (the first CSV line of `file`) looks like one topic of a PX4
/// ulog2csv export (pyulog: first column `timestamp`, µs since boot, then the
/// topic's fields: `x,y,z` of sensor_mag, `q[0]`... of vehicle_attitude,
/// `magnetometer_ga[0]`... of vehicle_magnetometer), the message telling how to
/// convert it, naming the ulog prefix when the file name ends in a known topic
/// (`LOG_sensor_mag_0.csv` → `--ulog-prefix LOG`); otherwise empty.
std::string px4_export_hint(const std::string& file, const std::vector<std::string>& header);

/// If directory `dir` holds the files of a PX4 ulog2csv export (a
/// `LOG_vehicle_attitude_N.csv` and a `LOG_sensor_mag_N.csv` or
/// `LOG_vehicle_magnetometer_N.csv` with the same LOG), the message telling how
/// to convert it (every such LOG named, at most a few); otherwise empty.
/// A directory that cannot be listed gives empty (the caller reports that).
std::string px4_directory_hint(const std::string& dir);

}  // namespace magcal::cli
