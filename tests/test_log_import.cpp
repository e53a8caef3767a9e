// log_import.hpp: stream mapping, merging (in memory), PX4 and BROAD presets on
// the real files in ../shared, and the exact errors for bad mappings.
#include "import_test_support.hpp"

#include "errors.hpp"
#include "log_import.hpp"
#include "log_reader.hpp"

#include <magcal/date.hpp>
#include <magcal/axis_map.hpp>
#include <magcal/date.hpp>
#include <magcal/stream_merge.hpp>

#include <cmath>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

using namespace magcal;
using namespace magcal::cli;
using magcal::test::input_error;
using magcal::test::write_tmp;

namespace {

std::string usage_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const CliError& e) {
    return e.what();
  }
  return "no error";
}

ImportSpec phone_spec(const magcal::test::PhoneLog& log) {
  ImportSpec s;
  s.mag = mag_spec_from_columns(log.mag_file, {{"t", "timestamp_ms"}, {"x", "mx"}, {"y", "my"}, {"z", "mz"}});
  s.attitude = attitude_spec_from_columns(
      log.attitude_file, {{"t", "timestamp_ms"}, {"qw", "rv_w"}, {"qx", "rv_x"}, {"qy", "rv_y"}, {"qz", "rv_z"}});
  s.mag.s_per_unit = s.attitude.s_per_unit = 1e-3;
  s.attitude.frame = AttitudeFrame::enu;
  s.attitude_of_sensor = true;
  std::string why;
  REQUIRE(parse_axis_map("x=y,y=x,z=-z", s.axis_map, why) == Status::ok);
  return s;
}

std::string px4_prefix() {
  return (magcal::test::shared_dir() / "data/real/px4/sample_log_small/sample_log_small").string();
}

}  // namespace

TEST_CASE("import merges a synthetic ENU phone log into body-frame mag and NED attitude", "[import]") {
  // a small clock origin, so the times are exact in double and the check is of the math
  const auto log = magcal::test::write_phone_log("merge", 5000.0);
  ImportSpec spec = phone_spec(log);
  // sparse position (1 Hz) with a date column: interpolated inside, held outside
  spec.position = position_spec_from_columns(
      write_tmp("merge_phone_gps.csv", "t,la,lo,h,dy\n5500,51.0,-114.0,1000,2023.9\n"
                                       "6500,51.001,-114.002,1010,2023.9\n"
                                       "7500,51.003,-114.002,1030,2023.9\n"),
      {{"t", "t"}, {"lat", "la"}, {"lon", "lo"}, {"alt", "h"}, {"decimal_year", "dy"}});
  spec.position->s_per_unit = 1e-3;
  ImportSummary sum;
  const std::vector<ImportedRow> rows = merge_streams(spec, sum);
  CHECK(sum.mag.rows == log.mag_rows);
  CHECK(sum.mag.out_of_order == 1);
  CHECK(sum.dropped_before == log.mag_before);
  CHECK(sum.dropped_after == log.mag_after);
  CHECK(sum.dropped_in_gap == 0);
  REQUIRE(rows.size() == static_cast<std::size_t>(log.mag_rows - log.mag_before - log.mag_after));
  CHECK(sum.attitude.rows == 401);
  CHECK(sum.attitude.intervals.median_s == Approx(0.01));
  CHECK(sum.mag.intervals.gaps == 0);
  double worst_mag = 0, worst_q = 0;
  for (const auto& r : rows) {
    const double t = (r.time_s - log.t0_ms * 1e-3);
    worst_mag = std::max(worst_mag, (r.mag_uT - log.field_body_uT(t)).norm());
    worst_q = std::max(worst_q, r.q_nb.angularDistance(magcal::test::PhoneLog::q_nb(t)));
    CHECK(r.q_nb.w() >= 0);
  }
  INFO("worst mag error " << worst_mag << " uT, worst attitude error " << worst_q << " rad");
  CHECK(worst_mag < 1e-6);
  CHECK(worst_q < 1e-8);
  // rows are in time order after the swap
  for (std::size_t i = 1; i < rows.size(); ++i) CHECK(rows[i].time_s >= rows[i - 1].time_s);
  // position: held before the first fix, linear between fixes
  CHECK(rows.front().lat_deg == 51.0);
  for (const auto& r : rows) {
    const double t = r.time_s - log.t0_ms * 1e-3;
    if (std::abs(t - 1.003) < 1e-6) CHECK(r.lat_deg == Approx(51.0 + 0.001 * 0.503).epsilon(1e-12));
    if (std::abs(t - 3.003) < 1e-6) CHECK(r.alt_m == 1030.0);
  }
  CHECK(rows.back().decimal_year == 2023.9);
  CHECK(sum.position_source == "stream");
  CHECK(sum.date_source == "column 'dy'");
}

TEST_CASE("import: slerp between sparse attitude samples and attitude gaps", "[import]") {
  // attitude at 0, 1 and 5 s (a 4 s gap), mag every 0.5 s
  const Eigen::Quaterniond q1(Eigen::AngleAxisd(deg_to_rad(90.0), Eigen::Vector3d::UnitZ()));
  char b[200];
  std::snprintf(b, sizeof b, "t,w,x,y,z\n0,1,0,0,0\n1,%.15f,0,0,%.15f\n5,%.15f,0,0,%.15f\n", q1.w(), q1.z(), q1.w(),
                q1.z());
  ImportSpec s;
  s.attitude = attitude_spec_from_columns(write_tmp("gap_att.csv", b),
                                          {{"t", "t"}, {"qw", "w"}, {"qx", "x"}, {"qy", "y"}, {"qz", "z"}});
  s.mag = mag_spec_from_columns(write_tmp("gap_mag.csv", "t,a,b,c\n0.5,10,0,40\n1,10,0,40\n1.5,10,0,40\n5,1,2,3\n"),
                                {{"t", "t"}, {"x", "a"}, {"y", "b"}, {"z", "c"}});
  s.mag.uT_per_unit = 1e-3;  // nT
  s.lat_deg = 45;
  s.lon_deg = 7;
  s.alt_m = 0;
  s.decimal_year = 2025.5;
  ImportSummary sum;
  const auto rows = merge_streams(s, sum);
  REQUIRE(rows.size() == 3);  // 1.5 s is inside the 4 s gap; 5 s is on a sample
  CHECK(sum.dropped_in_gap == 1);
  CHECK(sum.attitude.intervals.largest_s == 4.0);
  CHECK(rows[0].q_nb.angularDistance(Eigen::Quaterniond(Eigen::AngleAxisd(deg_to_rad(45.0), Eigen::Vector3d::UnitZ()))) < 1e-12);
  CHECK(rows[0].mag_uT.isApprox(Eigen::Vector3d(0.01, 0, 0.04)));
  CHECK(rows[1].q_nb.angularDistance(q1) < 1e-12);
  CHECK(rows[2].time_s == 5.0);
  CHECK(rows[2].decimal_year == 2025.5);
  CHECK(sum.position_source == "constants");
  CHECK(imported_row_text(rows[0]) ==
        "0.500000,0.0100,0.0000,0.0400,45.0000,0.0000,0.0000,45.00000000,7.00000000,0.000,2025.50000000,"
        "0.923879533,0.000000000,0.000000000,0.382683432");

  // a longer allowed gap keeps the 1.5 s sample
  s.max_attitude_gap_s = 5;
  CHECK(merge_streams(s, sum).size() == 4);
}

TEST_CASE("import: Euler attitude in NED degrees and in ENU radians for a FLU (ROS) body", "[import]") {
  ImportSpec s;
  s.mag = mag_spec_from_columns(write_tmp("euler_mag.csv", "t,a,b,c\n0,20,-3,45\n0.5,20,-3,45\n"),
                                {{"t", "t"}, {"x", "a"}, {"y", "b"}, {"z", "c"}});
  s.attitude = attitude_spec_from_columns(write_tmp("euler_att.csv", "t,h,p,r\n0,350,10,-20\n1,10,10,-20\n"),
                                          {{"t", "t"}, {"heading", "h"}, {"pitch", "p"}, {"roll", "r"}});
  s.lat_deg = s.lon_deg = s.alt_m = 0.0;
  s.decimal_year = 2025.0;
  ImportSummary sum;
  auto rows = merge_streams(s, sum);
  REQUIRE(rows.size() == 2);
  // midway between heading 350° and 10° is 0° (slerp crosses north, not 180°)
  const EulerAngles<double> e = euler_from_quaternion(rows[1].q_nb);
  CHECK(std::abs(rad_to_deg(e.heading_rad)) < 1e-9);
  CHECK(rad_to_deg(e.pitch_rad) == Approx(10.0).epsilon(1e-12));
  CHECK(rad_to_deg(e.roll_rad) == Approx(-20.0).epsilon(1e-12));
  CHECK(rows[1].mag_uT == Eigen::Vector3d(20, -3, 45));

  // ROS REP 103: ENU world, FLU body, yaw counter-clockwise from east, radians.
  // yaw 30° (pointing 60° east of north), level; the FLU axes map to magcal's FRD
  // body as x=x, y=-y, z=-z (a rotation), applied to the mag and the attitude.
  s.attitude = attitude_spec_from_columns(
      write_tmp("euler_enu.csv", "t,y,p,r\n0,0.5235987755982988,0,0\n1,0.5235987755982988,0,0\n"),
      {{"t", "t"}, {"heading", "y"}, {"pitch", "p"}, {"roll", "r"}});
  s.attitude.rad_per_angle_unit = 1.0;
  s.attitude.frame = AttitudeFrame::enu;
  s.attitude_of_sensor = true;
  std::string why;
  REQUIRE(parse_axis_map("x=x,y=-y,z=-z", s.axis_map, why) == Status::ok);
  rows = merge_streams(s, sum);
  REQUIRE(rows.size() == 2);
  const EulerAngles<double> f = euler_from_quaternion(rows[0].q_nb);
  CHECK(rad_to_deg(f.heading_rad) == Approx(60.0).epsilon(1e-12));
  CHECK(std::abs(rad_to_deg(f.pitch_rad)) < 1e-9);
  CHECK(std::abs(rad_to_deg(f.roll_rad)) < 1e-9);
  CHECK(rows[0].mag_uT == Eigen::Vector3d(20, 3, -45));
}

TEST_CASE("import: exact errors for bad mappings", "[import][errors]") {
  std::map<std::string, std::string> m;
  CHECK(parse_stream_columns("t=time,w=x", "--mag-columns", {"t", "x", "y", "z"}, m) ==
        "unknown key 'w' in --mag-columns (valid keys: t, x, y, z)");
  CHECK(parse_stream_columns("t=time,x", "--mag-columns", {"t", "x", "y", "z"}, m) ==
        "--mag-columns: expected key=COLUMN, got 'x'");
  CHECK(parse_stream_columns("t=a,t=b", "--mag-columns", {"t", "x", "y", "z"}, m) ==
        "key 't' given twice in --mag-columns");
  REQUIRE(parse_stream_columns(" t = time [s] ,x=m x", "--mag-columns", {"t", "x", "y", "z"}, m).empty());
  CHECK(m.at("t") == "time [s]");
  CHECK(m.at("x") == "m x");
  CHECK(usage_error([&] { mag_spec_from_columns("f.csv", m); }) == "--mag-columns needs t, x, y, z; missing 'y', 'z'");
  CHECK(usage_error([] { attitude_spec_from_columns("f.csv", {{"t", "t"}, {"qw", "a"}, {"qx", "b"}}); }) ==
        "--attitude-columns needs t and either qw, qx, qy, qz or heading, pitch, roll; missing 'qy', 'qz'");
  CHECK(usage_error([] { attitude_spec_from_columns("f.csv", {{"t", "t"}, {"qw", "a"}, {"roll", "b"}}); }) ==
        "--attitude-columns needs t and either qw, qx, qy, qz or heading, pitch, roll; got both quaternion and Euler keys");
  CHECK(usage_error([] { position_spec_from_columns("f.csv", {{"t", "t"}, {"lat", "a"}}); }) ==
        "--position-columns needs t, lat, lon, alt (optional decimal_year or utc); missing 'lon', 'alt'");

  // a column the file does not have: at the header line, with a suggestion
  ImportSpec s;
  s.mag = mag_spec_from_columns(write_tmp("err_mag.csv", "# phone\ntime,mag_x,mag_y,mag_z\n0,1,2,3\n"),
                                {{"t", "time"}, {"x", "magX"}, {"y", "mag_y"}, {"z", "mag_z"}});
  s.attitude = attitude_spec_from_columns(write_tmp("err_att.csv", "time,yaw,pitch,roll\n0,0,95,0\n"),
                                          {{"t", "time"}, {"heading", "yaw"}, {"pitch", "pitch"}, {"roll", "roll"}});
  s.lat_deg = s.lon_deg = s.alt_m = 0.0;
  s.decimal_year = 2025.0;
  ImportSummary sum;
  CHECK(input_error([&] { merge_streams(s, sum); }) ==
        "err_mag.csv:2: missing column 'magX' (--mag-columns x=magX) (did you mean 'mag_x'?)");
  s.mag.x = "mag_x";
  CHECK(input_error([&] { merge_streams(s, sum); }) ==
        "err_att.csv:2:5: column 'pitch': expected pitch in [-90, 90] degrees, got 95");
  s.attitude = attitude_spec_from_columns(write_tmp("err_q.csv", "time,a,b,c,d\n0,0.5,0.5,0.5,0\n"),
                                          {{"t", "time"}, {"qw", "a"}, {"qx", "b"}, {"qy", "c"}, {"qz", "d"}});
  CHECK(input_error([&] { merge_streams(s, sum); }) ==
        "err_q.csv:2:3: column 'a': quaternion (a, b, c, d) has norm 0.8660254037844386, expected 1 within 0.01 "
        "(scaled, or not a quaternion?)");
  s.attitude = attitude_spec_from_columns(write_tmp("err_late.csv", "time,a,b,c,d\n100,1,0,0,0\n101,1,0,0,0\n"),
                                          {{"t", "time"}, {"qw", "a"}, {"qx", "b"}, {"qy", "c"}, {"qz", "d"}});
  CHECK(usage_error([&] { merge_streams(s, sum); }) ==
        "nothing to import: all 1 magnetometer samples (0.000000 .. 0.000000 s) fall outside the attitude samples "
        "(100.000000 .. 101.000000 s) or in attitude gaps > 1 s: check --time-unit and that both streams use one clock");
  s.alt_m.reset();
  s.decimal_year.reset();
  CHECK(usage_error([&] { merge_streams(s, sum); }) ==
        "no position stream: give --position FILE, or the constants --lat, --lon, --alt and --date (missing: --alt, --date)");
}

TEST_CASE("PX4 preset on the real sample_log_small export", "[import][px4][real]") {
  MAGCAL_REQUIRE_SHARED();
  const ImportSpec spec = px4_preset(px4_prefix(), "vehicle_magnetometer");
  REQUIRE(spec.position.has_value());
  ImportSummary sum;
  const auto rows = merge_streams(spec, sum);
  // 319 mag rows; the first (20.310847 s) precedes the first attitude (20.326716 s)
  CHECK(sum.mag.rows == 319);
  CHECK(sum.attitude.rows == 1298);
  CHECK(sum.position.rows == 32);
  CHECK(sum.dropped_before == 1);
  REQUIRE(rows.size() == static_cast<std::size_t>(319 - sum.dropped_before - sum.dropped_after));
  // Gauss → µT: row 2 of the file is (0.435125, −0.1201677, −0.060873084) G at 20470848 µs
  CHECK(rows[0].time_s == Approx(20.470848).epsilon(1e-12));
  CHECK(rows[0].mag_uT.x() == Approx(43.5125).epsilon(1e-12));
  CHECK(rows[0].mag_uT.y() == Approx(-12.01677).epsilon(1e-12));
  CHECK(rows[0].mag_uT.z() == Approx(-6.0873084).epsilon(1e-12));
  // the quaternion convention (PROVENANCE): the first attitude sample q = (0.9926282,
  // 0.009468006, 0.00018696938, 0.1208285) is yaw +13.9° as body → NED; the first
  // mag row lies between attitude rows 1 (20.326716 s) and 2 (20.488019 s).
  const Eigen::Quaterniond a0 = Eigen::Quaterniond(0.9926282, 0.009468006, 0.00018696938, 0.1208285).normalized();
  const Eigen::Quaterniond a1 = Eigen::Quaterniond(0.9933621, 0.00951428, 0.000101051766, 0.114635274).normalized();
  CHECK(rad_to_deg(euler_from_quaternion(a0).heading_rad) == Approx(13.9).margin(0.05));
  const double f = (20.470848 - 20.326716) / (20.488019 - 20.326716);
  CHECK(rows[0].q_nb.angularDistance(slerp(a0, a1, f)) < 1e-9);
  const double h0 = rad_to_deg(euler_from_quaternion(rows[0].q_nb).heading_rad);
  CHECK(h0 > 13.0);
  CHECK(h0 < 13.9);
  CHECK(rad_to_deg(euler_from_quaternion(rows[0].q_nb).roll_rad) == Approx(1.05).margin(0.1));
  // date from time_utc_usec: 2021-04-21 06:30:58.6 UTC at the first mag sample
  const double utc_first = (1618986658600345.0 - 20471648.0) * 1e-6 + 20.470848;
  CHECK(rows[0].decimal_year == Approx(decimal_year(2021, 4, 21, utc_first - 1618963200.0)).epsilon(1e-12));
  CHECK(sum.first_utc == "2021-04-21T06:30:58");
  // position from the GPS (ellipsoidal height)
  CHECK(rows[0].lat_deg == Approx(63.4170622).epsilon(1e-9));  // first fix held: mag precedes it by 0.8 ms
  CHECK(rows[0].lon_deg == Approx(10.4082151).epsilon(1e-9));
  CHECK(rows[0].alt_m == Approx(106.766).epsilon(1e-9));
  for (const auto& r : rows) {
    CHECK(std::abs(r.lat_deg - 63.41705) < 1e-4);
    CHECK(std::abs(r.alt_m - 104.3) < 5.0);
    CHECK(std::abs(r.mag_uT.norm() - 45.0) < 3.0);  // |B| 45.0 ± 0.7 µT (PROVENANCE)
  }
  CHECK(sum.date_source == "UTC column 'time_utc_usec'");

  // sensor_mag_1: the external (prime) mag, 1 Hz, timestamp_sample
  ImportSummary s1;
  const auto r1 = merge_streams(px4_preset(px4_prefix(), "sensor_mag_1"), s1);
  CHECK(s1.mag.rows == 6);
  REQUIRE(r1.size() == 6);
  CHECK(r1[0].time_s == Approx(21.309716).epsilon(1e-12));
  CHECK(r1[0].mag_uT.x() == Approx(42.62049).epsilon(1e-12));

  // the same log without its GPS file: an error unless the constants are given
  const auto dir = magcal::test::tmp_dir() / "px4_nogps";
  std::filesystem::create_directories(dir);
  std::filesystem::remove(dir / "log_sensor_gps_0.csv");  // left by an interrupted run
  for (const char* t : {"vehicle_magnetometer_0", "vehicle_attitude_0"})
    std::filesystem::copy_file(px4_prefix() + "_" + t + ".csv", dir / (std::string("log_") + t + ".csv"),
                               std::filesystem::copy_options::overwrite_existing);
  ImportSpec ng = px4_preset((dir / "log").string(), "vehicle_magnetometer");
  CHECK_FALSE(ng.position.has_value());
  const std::string p = (dir / "log").string();
  CHECK(usage_error([&] { merge_streams(ng, s1); }) ==
        "no position stream (no " + p + "_vehicle_gps_position_0.csv or " + p +
            "_sensor_gps_0.csv): give the constants --lat, --lon, --alt and --date (missing: --lat, --lon, --alt, --date)");
  ng.lat_deg = 63.417;
  ng.lon_deg = 10.408;
  ng.alt_m = 104.3;
  ng.decimal_year = decimal_year(2021, 4, 21);
  CHECK(merge_streams(ng, s1).size() == 318);
  CHECK(s1.position_source == "constants");
  CHECK(s1.date_source == "--date");

  // a PX4 v1.14+ sensor_gps file (degrees, metres) instead: rows without a 3D fix
  // (fix_type < 3, time_utc_usec 0) are skipped, the others interpolated
  magcal::test::write_tmp("px4_nogps/log_sensor_gps_0.csv",
                          "timestamp,time_utc_usec,latitude_deg,longitude_deg,altitude_ellipsoid_m,fix_type\n"
                          "20000000,0,0.0,0.0,0.0,0\n"
                          "21000000,1618986659128697,63.5,10.5,100.0,3\n"
                          "22000000,1618986660128697,63.6,10.7,110.0,4\n");
  const ImportSpec sg = px4_preset((dir / "log").string(), "vehicle_magnetometer");
  REQUIRE(sg.position.has_value());
  CHECK(sg.position->lat == "latitude_deg");
  const auto rg = merge_streams(sg, s1);
  CHECK(s1.position.rows == 2);
  CHECK(s1.position.skipped == 1);
  REQUIRE(rg.size() == 318);
  CHECK(rg.front().lat_deg == 63.5);  // held before the first fix
  CHECK(rg.back().alt_m == 110.0);    // held after the last
  for (const auto& r : rg)
    if (std::abs(r.time_s - 21.5) < 0.011) CHECK(r.lat_deg == Approx(63.5 + 0.1 * (r.time_s - 21.0)).epsilon(1e-12));
  CHECK(rg.front().decimal_year == Approx(rows[0].decimal_year).epsilon(1e-12));  // same UTC offset as the real GPS
  std::filesystem::remove(dir / "log_sensor_gps_0.csv");

  CHECK(usage_error([] { px4_preset(px4_prefix(), "mag"); }) ==
        "--mag-topic: expected vehicle_magnetometer, sensor_mag or sensor_mag_N, got 'mag'");
  const std::string missing = input_error([] { px4_preset(px4_prefix(), "sensor_mag_7"); });
  CHECK(missing.find("sample_log_small_sensor_mag_7.csv: cannot open: no such file (PX4 preset: expected ulog2csv's "
                     "<log>_sensor_mag_7.csv next to --ulog-prefix ") != std::string::npos);
}

TEST_CASE("BROAD preset round-trips a real BROAD file", "[import][broad][real]") {
  MAGCAL_REQUIRE_SHARED();
  const std::string file =
      (magcal::test::shared_dir() / "data/real/broad/broad_05_undisturbed_slow_rotation_with_breaks_B.csv").string();
  ImportSummary sum;
  const auto rows = merge_streams(broad_preset(file), sum);
  CHECK(sum.mag.rows == 57203);
  REQUIRE(rows.size() == 57203);  // same clock: nothing interpolated, nothing dropped
  CHECK(sum.dropped_in_gap == 0);
  CHECK(sum.mag.intervals.median_s == Approx(1 / 285.714).epsilon(1e-3));

  // compare every row with the file as LogReader (the log contract) reads it
  const std::string out = (magcal::test::tmp_dir() / "broad05_imported.csv").string();
  write_imported(out, rows);
  LogOptions lo;
  LogReader orig(file, lo, [](const std::string&, long, const std::string&) {});
  LogReader back(out, lo, [](const std::string&, long, const std::string&) {});
  LogRecord a, b;
  long n = 0;
  double worst_mag = 0, worst_q = 0, worst_t = 0;
  while (orig.next(a)) {
    REQUIRE(back.next(b));
    ++n;
    worst_t = std::max(worst_t, std::abs(a.time_s - b.time_s));
    worst_mag = std::max(worst_mag, (a.mag_uT - b.mag_uT).cwiseAbs().maxCoeff());
    worst_q = std::max(worst_q, a.q_nb.angularDistance(b.q_nb));
    if (a.lat_deg != b.lat_deg || a.lon_deg != b.lon_deg || a.alt_m != b.alt_m || a.decimal_year != b.decimal_year)
      FAIL("position/date differ at line " << a.line);
  }
  CHECK_FALSE(back.next(b));
  CHECK(n == 57203);
  INFO("worst time " << worst_t << " s, mag " << worst_mag << " uT, attitude " << worst_q << " rad");
  CHECK(worst_t == 0.0);
  CHECK(worst_mag == 0.0);
  CHECK(worst_q < 1e-8);
}
