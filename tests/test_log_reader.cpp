#include "io_test_support.hpp"
#include "log_reader.hpp"
#include "magcal/date.hpp"
#include "magcal/frames.hpp"
#include "magcal/unit_check.hpp"

#include <CLI/CLI.hpp>

#include <cmath>
#include <vector>

using namespace magcal;
using namespace magcal::cli;
using magcal::test::input_error;
using magcal::test::write_tmp;

namespace {

const char* full_header =
    "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,decimal_year\n";

struct Collected {
  std::vector<LogRecord> records;
  std::vector<std::string> warnings;  // "LINE: what"
  LogSummary summary;
};

Collected read_all(const std::string& path, const LogOptions& opts = LogOptions()) {
  Collected c;
  LogReader r(path, opts, [&c](const std::string&, long line, const std::string& w) {
    c.warnings.push_back(std::to_string(line) + ": " + w);
  });
  LogRecord rec;
  while (r.next(rec)) c.records.push_back(rec);
  c.summary = r.summary();
  return c;
}

std::string log_error(const std::string& name, const std::string& content,
                      const LogOptions& opts = LogOptions()) {
  const auto p = write_tmp(name, content);
  return input_error([&] { read_all(p, opts); });
}

}  // namespace

TEST_CASE("log: a full log reads into records", "[log]") {
  const auto p = write_tmp("log_full.csv", std::string(full_header) +
                                               "0.0,10,20,30,90,0,0,51,-114,1100,2026.5\n"
                                               "0.1,11,21,31,-90,10,-20,51,-114,1100,2026.5\n");
  const Collected c = read_all(p);
  REQUIRE(c.records.size() == 2);
  CHECK(c.warnings.empty());
  const LogRecord& r = c.records[0];
  CHECK(r.line == 2);
  CHECK(r.mag_uT == Eigen::Vector3d(10, 20, 30));
  CHECK(r.has_heading);
  CHECK(r.lat_deg == 51.0);
  CHECK(r.lon_deg == -114.0);
  CHECK(r.alt_m == 1100.0);
  CHECK(r.decimal_year == 2026.5);
  const auto e = euler_from_quaternion(c.records[1].q_nb);
  CHECK(rad_to_deg(e.heading_rad) == Approx(-90.0));
  CHECK(rad_to_deg(e.pitch_rad) == Approx(10.0));
  CHECK(rad_to_deg(e.roll_rad) == Approx(-20.0));
  CHECK(c.summary.records == 2);
  CHECK(c.summary.attitude == AttitudeSource::euler);
  CHECK(c.summary.last_time_s == 0.1);
}

TEST_CASE("log: empty file and header only", "[log]") {
  CHECK(log_error("log_empty.csv", "") == "log_empty.csv: file is empty, expected a CSV header row");
  CHECK(log_error("log_header_only.csv", std::string("# phone log\n") + full_header + "\n") ==
        "log_header_only.csv:2: no data rows: the file has only a header");
}

TEST_CASE("log: missing columns are listed with suggestions", "[log]") {
  CHECK(log_error("log_missing.csv",
                  "time,magX,magY,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,"
                  "decimal_year\n0,1,2,3,0,0,0,0,0,0,2026\n") ==
        "log_missing.csv:1: missing column 'time_s' (did you mean 'time'?); missing column "
        "'mag_x' (did you mean 'magX'?); missing column 'mag_y' (did you mean 'magY'?)");
  CHECK(log_error("log_no_position.csv", "time_s,mag_x,mag_y,mag_z,pitch_deg,roll_deg\n0,1,2,3,0,0\n") ==
        "log_no_position.csv:1: missing column 'lat_deg' (or give --lat); missing column 'lon_deg' "
        "(or give --lon); missing column 'decimal_year' (or a 'date' column, or give --date)");
  CHECK(log_error("log_no_attitude.csv", "time_s,mag_x,mag_y,mag_z,lat,lon_deg,decimal_year\n0,1,2,3,0,0,2026\n") ==
        "log_no_attitude.csv:1: missing column 'heading_deg' (or give qw, qx, qy, qz); missing "
        "column 'pitch_deg' (or give qw, qx, qy, qz); missing column 'roll_deg' (or give qw, qx, "
        "qy, qz); missing column 'lat_deg' (did you mean 'lat'?) (or give --lat)");
  CHECK(log_error("log_partial_q.csv",
                  "time_s,mag_x,mag_y,mag_z,qw,qx,lat_deg,lon_deg,decimal_year\n0,1,2,3,1,0,0,0,2026\n") ==
        "log_partial_q.csv:1: missing column 'qy' (a quaternion needs all of qw, qx, qy, qz); "
        "missing column 'qz' (a quaternion needs all of qw, qx, qy, qz)");
  CHECK(log_error("log_dup_col.csv",
                  "time_s,mag_x,mag_y,mag_x\n0,1,2,3\n") ==
        "log_dup_col.csv:1:20: column 'mag_x' appears twice in the header (columns 2 and 4)");
}

TEST_CASE("log: bad fields name line, column and what was expected", "[log]") {
  const std::string h = full_header;
  CHECK(log_error("log_nonnumeric.csv", h + "0,10,abc,30,0,0,0,51,-114,0,2026\n") ==
        "log_nonnumeric.csv:2:6: column 'mag_y': expected a number, got \"abc\"");
  CHECK(log_error("log_nan.csv", h + "0,10,20,NaN,0,0,0,51,-114,0,2026\n") ==
        "log_nan.csv:2:9: column 'mag_z': expected a finite number, got \"NaN\"");
  CHECK(log_error("log_inf.csv", h + "0,inf,20,30,0,0,0,51,-114,0,2026\n") ==
        "log_inf.csv:2:3: column 'mag_x': expected a finite number, got \"inf\"");
  CHECK(log_error("log_empty_field.csv", h + "0,10,20,30,0,,0,51,-114,0,2026\n") ==
        "log_empty_field.csv:2:14: column 'pitch_deg': empty field, expected a number");
  CHECK(log_error("log_pitch.csv", h + "0,10,20,30,0,95,0,51,-114,0,2026\n") ==
        "log_pitch.csv:2:14: column 'pitch_deg': expected pitch in [-90, 90] degrees, got 95");
  CHECK(log_error("log_roll.csv", h + "0,10,20,30,0,0,-181,51,-114,0,2026\n") ==
        "log_roll.csv:2:16: column 'roll_deg': expected roll in [-180, 180] degrees, got -181");
  CHECK(log_error("log_heading.csv", h + "0,10,20,30,nan,0,0,51,-114,0,2026\n") ==
        "log_heading.csv:2:12: column 'heading_deg': expected a finite number, got \"nan\"");
  CHECK(log_error("log_lat.csv", h + "0,10,20,30,0,0,0,91.5,-114,0,2026\n") ==
        "log_lat.csv:2:18: column 'lat_deg': expected latitude in [-90, 90] degrees, got 91.5");
  CHECK(log_error("log_lon.csv", h + "0,10,20,30,0,0,0,51,-400,0,2026\n") ==
        "log_lon.csv:2:21: column 'lon_deg': expected longitude in [-360, 360] degrees, got -400");
  CHECK(log_error("log_ragged.csv", h + "0,10,20,30,0,0,0,51,-114,0\n") ==
        "log_ragged.csv:2:27: expected 11 fields as in the header, got 10 (the row ends before "
        "column 'decimal_year')");
}

TEST_CASE("log: headings in [0, 360) and (-180, 180] are the same attitude", "[log]") {
  const auto p = write_tmp("log_heading_ranges.csv", std::string(full_header) +
                                                         "0,1,2,3,270,5,6,0,0,0,2026\n"
                                                         "1,1,2,3,-90,5,6,0,0,0,2026\n"
                                                         "2,1,2,3,-180,5,6,0,0,0,2026\n"
                                                         "3,1,2,3,180,5,6,0,0,0,2026\n");
  const Collected c = read_all(p);
  REQUIRE(c.records.size() == 4);
  CHECK(c.records[0].q_nb.angularDistance(c.records[1].q_nb) < 1e-12);
  CHECK(c.records[2].q_nb.angularDistance(c.records[3].q_nb) < 1e-12);
}

TEST_CASE("log: any finite heading is wrapped into 0..360 deg, outside -360..720 one warning", "[log]") {
  // 360.000 is what "% 360" then "%.3f" prints for 359.9996: the same attitude as 0.
  auto p = write_tmp("log_heading_wrap.csv", std::string(full_header) +
                                                 "0,1,2,3,360.000,5,6,0,0,0,2026\n"
                                                 "1,1,2,3,0,5,6,0,0,0,2026\n"
                                                 "2,1,2,3,-350,5,6,0,0,0,2026\n"
                                                 "3,1,2,3,10,5,6,0,0,0,2026\n"
                                                 "4,1,2,3,719.5,5,6,0,0,0,2026\n"
                                                 "5,1,2,3,-0.5,5,6,0,0,0,2026\n");
  Collected c = read_all(p);
  REQUIRE(c.records.size() == 6);
  CHECK(c.warnings.empty());  // all inside [-360, 720)
  CHECK(c.records[0].q_nb.angularDistance(c.records[1].q_nb) < 1e-12);
  CHECK(c.records[2].q_nb.angularDistance(c.records[3].q_nb) < 1e-12);
  CHECK(c.records[4].q_nb.angularDistance(c.records[5].q_nb) < 1e-12);
  CHECK(std::abs(rad_to_deg(euler_from_quaternion(c.records[4].q_nb).heading_rad) + 0.5) < 1e-9);

  // Far outside: accepted and wrapped, one warning for the whole log (not per row).
  p = write_tmp("log_heading_far.csv", std::string(full_header) +
                                           "0,1,2,3,7210,5,6,0,0,0,2026\n"
                                           "1,1,2,3,10,5,6,0,0,0,2026\n"
                                           "2,1,2,3,-3590,5,6,0,0,0,2026\n"
                                           "3,1,2,3,-720,5,6,0,0,0,2026\n");
  c = read_all(p);
  REQUIRE(c.records.size() == 4);
  REQUIRE(c.warnings.size() == 1);
  CHECK(c.warnings[0] ==
        "2: column 'heading_deg': heading 7210 deg is outside [-360, 720): wrapped into [0, 360) (further such "
        "values are not reported)");
  CHECK(c.records[0].q_nb.angularDistance(c.records[1].q_nb) < 1e-9);
  CHECK(c.records[2].q_nb.angularDistance(c.records[1].q_nb) < 1e-9);
  CHECK(std::abs(euler_from_quaternion(c.records[3].q_nb).heading_rad) < 1e-9);
}

TEST_CASE("log: time must not decrease, duplicates warn and are counted", "[log]") {
  const std::string h = full_header;
  CHECK(log_error("log_backwards.csv", h + "1.0,1,2,3,0,0,0,0,0,0,2026\n"
                                           "# gap\n"
                                           "0.5,1,2,3,0,0,0,0,0,0,2026\n") ==
        "log_backwards.csv:4:1: column 'time_s': time goes backwards (0.5 s after 1 s at line 2); "
        "time_s must not decrease");
  std::string s = h;
  for (int i = 0; i < 8; ++i) s += "2.5,1,2,3,0,0,0,0,0,0,2026\n";
  s += "3,1,2,3,0,0,0,0,0,0,2026\n";
  const Collected c = read_all(write_tmp("log_duplicates.csv", s));
  CHECK(c.records.size() == 9);
  CHECK(c.summary.duplicate_times == 7);
  REQUIRE(c.warnings.size() == 5);
  CHECK(c.warnings[0] == "3: duplicate time 2.5 s (same as line 2): the row is kept");
  CHECK(c.warnings[4] == "7: duplicate time 2.5 s (same as line 6): the row is kept (further "
                         "duplicate-time warnings suppressed)");
}

TEST_CASE("log: dates from a date column, a decimal_year column or --date", "[log]") {
  const std::string h = "time_s,mag_x,mag_y,mag_z,pitch_deg,roll_deg,lat_deg,lon_deg,date\n";
  const Collected c = read_all(write_tmp("log_date.csv", h + "0,1,2,3,0,0,0,0,2026-06-01T06:00:00Z\n"));
  REQUIRE(c.records.size() == 1);
  CHECK(c.records[0].decimal_year == Approx(decimal_year(2026, 6, 1, 21600.0)).epsilon(1e-14));
  CHECK_FALSE(c.records[0].has_heading);
  CHECK(c.summary.attitude == AttitudeSource::tilt_only);
  CHECK(c.warnings == std::vector<std::string>{
                          "1: no column 'alt_m' and no --alt: assuming 0 m above the ellipsoid "
                          "(the field changes by about 0.03% per km)"});
  CHECK(log_error("log_bad_date.csv", h + "0,1,2,3,0,0,0,0,2026/06/01\n") ==
        "log_bad_date.csv:2:17: column 'date': expected an ISO date YYYY-MM-DD[THH:MM[:SS]], got "
        "\"2026/06/01\"");
  CHECK(log_error("log_bad_day.csv", h + "0,1,2,3,0,0,0,0,2026-02-30\n") ==
        "log_bad_day.csv:2:17: column 'date': expected an ISO date YYYY-MM-DD[THH:MM[:SS]], got "
        "\"2026-02-30\"");
  LogOptions o;
  o.decimal_year = 2025.25;
  o.alt_m = 12.0;
  const Collected d = read_all(write_tmp("log_date_const.csv", h + "0,1,2,3,0,0,0,0,garbage\n"), o);
  REQUIRE(d.records.size() == 1);
  CHECK(d.records[0].decimal_year == 2025.25);
  CHECK(d.records[0].alt_m == 12.0);
  CHECK(d.warnings == std::vector<std::string>{"1: --date overrides the log's column 'date'"});
}

TEST_CASE("log: constant position replaces missing columns", "[log]") {
  LogOptions o;
  o.lat_deg = -33.9;
  o.lon_deg = 151.2;
  o.alt_m = 40.0;
  o.decimal_year = 2026.0;
  const Collected c = read_all(write_tmp("log_constants.csv",
                                         "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg\n"
                                         "0,1,2,3,10,0,0\n"),
                               o);
  REQUIRE(c.records.size() == 1);
  CHECK(c.records[0].lat_deg == -33.9);
  CHECK(c.records[0].lon_deg == 151.2);
  CHECK(c.records[0].alt_m == 40.0);
  CHECK(c.warnings.empty());
}

TEST_CASE("log: magnetometer unit conversion", "[log]") {
  const std::string s = std::string(full_header) + "0,20000,-5000,45000,0,0,0,0,0,0,2026\n";
  const auto p = write_tmp("log_units.csv", s);
  LogOptions o;
  o.mag_unit = MagUnit::nT;
  CHECK(read_all(p, o).records[0].mag_uT.isApprox(Eigen::Vector3d(20, -5, 45), 1e-15));
  o.mag_unit = MagUnit::mG;
  CHECK(read_all(p, o).records[0].mag_uT.isApprox(Eigen::Vector3d(2000, -500, 4500), 1e-15));
  o.mag_unit = MagUnit::G;
  CHECK(read_all(p, o).records[0].mag_uT.isApprox(Eigen::Vector3d(2e6, -5e5, 4.5e6), 1e-15));
  MagUnit u{};
  CHECK(parse_mag_unit("NT", u));
  CHECK(u == MagUnit::nT);
  CHECK(parse_mag_unit("\xC2\xB5T", u));
  CHECK(u == MagUnit::uT);
  CHECK_FALSE(parse_mag_unit("T", u));
}

TEST_CASE("log: unit check messages name the unit, never overrule an explicit --mag-unit", "[log]") {
  UnitCheckResult<double> r;
  r.verdict = UnitVerdict::inconsistent;
  r.evidence = UnitEvidence::field_change;
  r.ratio = 998.0;
  r.pairs = 42;
  r.model_field_uT = 48.2;
  r.match = 0;  // factors for uT: nT, mG, G in that order (apply_unit_check)
  std::optional<MagUnit> u;
  CHECK(unit_check_message(r, MagUnit::uT, u) ==
        "the magnetometer readings change 998x as much as the model field (48.2 uT) turned by the reference "
        "attitude (median over 42 pairs of samples; --mag-unit uT): the log looks like nT; use --mag-unit nT");
  CHECK(u == MagUnit::nT);
  r.match = 0;  // read as nT, the candidates are uT, mG, G: a log in uT read as nT
  r.ratio = 0.001;
  CHECK(unit_check_message(r, MagUnit::nT, u).find("the log looks like uT; use --mag-unit uT") != std::string::npos);
  CHECK(u == MagUnit::uT);
  r.match = -1;
  r.ratio = 3.5;
  CHECK(unit_check_message(r, MagUnit::uT, u).find("no unit explains it") != std::string::npos);
  CHECK_FALSE(u.has_value());
  r.verdict = UnitVerdict::consistent;
  CHECK(unit_check_message(r, MagUnit::uT, u).empty());
  r.verdict = UnitVerdict::undetermined;
  CHECK(unit_check_message(r, MagUnit::uT, u).empty());

  // A turning walk with 500 uT of hard iron, written in mG.
  UnitCheck<double> check;
  const Eigen::Vector3d field(22.8, 0.6, 41.2), hard_iron(-300.0, 250.0, -320.0);
  for (int i = 0; i < 2000; ++i) {
    const double yaw = 0.01 * i, roll = 0.3 * std::sin(0.037 * i);
    Sample<double> s;
    s.q_nb = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
    s.field_ned_uT = field;
    s.mag_raw_uT = 10.0 * (s.field_body_uT() + hard_iron);
    check.add(s);
  }
  LogOptions opts;
  CHECK_THROWS_WITH(apply_unit_check("walk.csv", check, opts),
                    Catch::Contains("the log looks like mG; use --mag-unit mG"));
  opts.mag_unit_given = true;  // --mag-unit uT given: a warning, no refusal
  CHECK_NOTHROW(apply_unit_check("walk.csv", check, opts));
  CLI::App app;
  LogOptions parsed;
  add_log_options(app, parsed);
  app.parse("--mag-unit uT", false);
  CHECK(parsed.mag_unit_given);
  CHECK(parsed.mag_unit == MagUnit::uT);
  LogOptions defaults;
  CHECK_FALSE(defaults.mag_unit_given);
}

TEST_CASE("log: --columns maps other header names", "[log]") {
  LogOptions o;
  REQUIRE(parse_column_map("mag_x=MagX, mag_y = MagY,mag_z=MagZ,heading_deg=yaw", o.columns) == "");
  const auto p = write_tmp("log_mapped.csv",
                           "time_s,MagX,MagY,MagZ,yaw,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,"
                           "decimal_year,extra\n0,1,2,3,45,0,0,0,0,0,2026,zzz\n");
  const Collected c = read_all(p, o);
  REQUIRE(c.records.size() == 1);
  CHECK(c.records[0].mag_uT == Eigen::Vector3d(1, 2, 3));
  CHECK(rad_to_deg(euler_from_quaternion(c.records[0].q_nb).heading_rad) == Approx(45.0));
  // A mapped name that is absent names both.
  LogOptions bad;
  REQUIRE(parse_column_map("mag_x=Mx", bad.columns) == "");
  CHECK(input_error([&] { read_all(p, bad); }) ==
        "log_mapped.csv:1: missing column 'Mx' (mag_x, from --columns) (did you mean 'MagX'?); "
        "missing column 'mag_y' (did you mean 'MagY'?); missing column 'mag_z' (did you mean "
        "'MagZ'?)");
  std::map<std::string, std::string> m;
  CHECK(parse_column_map("magx=MagX", m) ==
        "unknown column key 'magx' in --columns (valid keys: time_s, mag_x, mag_y, mag_z, "
        "heading_deg, pitch_deg, roll_deg, qw, qx, qy, qz, lat_deg, lon_deg, alt_m, "
        "decimal_year, date)");
  CHECK(parse_column_map("mag_x", m) == "--columns item 'mag_x' is not KEY=NAME (e.g. mag_x=MagX)");
  LogOptions twice;
  REQUIRE(parse_column_map("mag_x=MagX,mag_y=MagX", twice.columns) == "");
  CHECK(input_error([&] { read_all(p, twice); }) ==
        "log_mapped.csv:1:8: column 'MagX' would be read as both 'mag_x' and 'mag_y': check "
        "--columns");
  CHECK(parse_column_map("mag_x=a,mag_x=b", m) == "column key 'mag_x' is mapped twice in --columns");
}

TEST_CASE("log: quaternion and Euler logs give the same attitude", "[log]") {
  std::string euler = full_header;
  std::string quat =
      "time_s,mag_x,mag_y,mag_z,qw,qx,qy,qz,lat_deg,lon_deg,alt_m,decimal_year\n";
  const double angles[][3] = {{0, 0, 0}, {30, 10, -5}, {-120, 45, 170}, {359, -89, 1}, {200, 60, -60}};
  int t = 0;
  for (const auto& a : angles) {
    char row[256];
    std::snprintf(row, sizeof row, "%d,1,2,3,%.17g,%.17g,%.17g,0,0,0,2026\n", t, a[0], a[1], a[2]);
    euler += row;
    const Quaternion<double> q = quaternion_from_euler(
        EulerAngles<double>{deg_to_rad(a[0]), deg_to_rad(a[1]), deg_to_rad(a[2])});
    std::snprintf(row, sizeof row, "%d,1,2,3,%.17g,%.17g,%.17g,%.17g,0,0,0,2026\n", t, q.w(), q.x(),
                  q.y(), q.z());
    quat += row;
    ++t;
  }
  const Collected e = read_all(write_tmp("log_equiv_euler.csv", euler));
  const Collected q = read_all(write_tmp("log_equiv_quat.csv", quat));
  REQUIRE(e.records.size() == q.records.size());
  CHECK(q.summary.attitude == AttitudeSource::quaternion);
  for (std::size_t i = 0; i < e.records.size(); ++i) {
    INFO("row " << i);
    CHECK(e.records[i].q_nb.angularDistance(q.records[i].q_nb) < 1e-12);
    const Eigen::Vector3d v(20, 3, 45);
    CHECK((rotation_ned_to_body(e.records[i].q_nb) * v)
              .isApprox(rotation_ned_to_body(q.records[i].q_nb) * v, 1e-12));
  }
}

TEST_CASE("log: quaternion wins over Euler angles, its norm is checked", "[log]") {
  const std::string h =
      "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,qw,qx,qy,qz,lat_deg,lon_deg,"
      "decimal_year\n";
  const Collected c =
      read_all(write_tmp("log_both.csv", h + "0,1,2,3,999,999,999,1.004,0,0,0,0,0,2026\n"));
  REQUIRE(c.records.size() == 1);
  CHECK(c.records[0].q_nb.norm() == Approx(1.0).epsilon(1e-15));
  CHECK(c.records[0].q_nb.w() == Approx(1.0));
  CHECK(c.summary.normalised_quaternions == 1);
  // The quaternion is used silently (magcal's own logs carry both); only the
  // normalisation is reported.
  REQUIRE(c.warnings.size() == 1);
  CHECK(log_error("log_q_norm.csv", h + "0,1,2,3,0,0,0,0.5,0.5,0,0,0,0,2026\n") ==
        "log_q_norm.csv:2:15: column 'qw': quaternion (qw, qx, qy, qz) has norm 0.7071067811865476, "
        "expected 1 within 0.01 (scaled, or not a quaternion?)");
}

TEST_CASE("log: empty heading means no reference heading for that row", "[log]") {
  const Collected c = read_all(write_tmp(
      "log_no_heading_rows.csv", std::string(full_header) + "0,1,2,3,,5,0,0,0,0,2026\n"
                                                            "1,1,2,3,7,5,0,0,0,0,2026\n"));
  REQUIRE(c.records.size() == 2);
  CHECK_FALSE(c.records[0].has_heading);
  CHECK(c.records[1].has_heading);
  CHECK(c.summary.rows_without_heading == 1);
  CHECK(rad_to_deg(euler_from_quaternion(c.records[0].q_nb).pitch_rad) == Approx(5.0));
}

TEST_CASE("log: reference-free logs when attitude is not required", "[log]") {
  LogOptions o;
  o.require_attitude = false;
  const Collected c = read_all(
      write_tmp("log_mag_only.csv", "time_s,mag_x,mag_y,mag_z,lat_deg,lon_deg,alt_m,decimal_year\n"
                                    "0,1,2,3,0,0,0,2026\n"),
      o);
  REQUIRE(c.records.size() == 1);
  CHECK_FALSE(c.records[0].has_heading);
  CHECK(c.summary.attitude == AttitudeSource::none);
}

TEST_CASE("log options: declared once with validators", "[log]") {
  CLI::App app;
  LogOptions o;
  add_log_options(app, o);
  const char* argv[] = {"x", "--columns", "mag_x=MX", "--mag-unit", "nt", "--lat", "45.5",
                        "--lon", "-73.6", "--alt", "30", "--date", "2026-06-01"};
  app.parse(static_cast<int>(std::size(argv)), argv);
  CHECK(o.columns.at("mag_x") == "MX");
  CHECK(o.mag_unit == MagUnit::nT);
  CHECK(*o.lat_deg == 45.5);
  CHECK(*o.lon_deg == -73.6);
  CHECK(*o.alt_m == 30.0);
  CHECK(*o.decimal_year == Approx(decimal_year(2026, 6, 1)));
  const auto rejects = [](std::vector<const char*> args) {
    CLI::App a;
    LogOptions lo;
    add_log_options(a, lo);
    args.insert(args.begin(), "x");
    try {
      a.parse(static_cast<int>(args.size()), args.data());
    } catch (const CLI::ParseError&) {
      return true;
    }
    return false;
  };
  CHECK(rejects({"--lat", "91"}));
  CHECK(rejects({"--mag-unit", "T"}));
  CHECK(rejects({"--columns", "nope=x"}));
  CHECK(rejects({"--date", "2026-13-01"}));
  CHECK_FALSE(rejects({"--date", "2026.5"}));
}

TEST_CASE("log: a huge header fails fast with the missing-column message (found by fuzzing)", "[log]") {
  // Regression: the "did you mean" search ran an edit distance against every
  // header field for every missing column (minutes for 10^5 fields or a 1 MiB
  // name). Now only the first 1000 fields, of a length within reach, are tried.
  std::string wide;
  for (int i = 0; i < 100000; ++i) wide += "ab,";
  wide += "mag_y,mag_z,pitch_deg,roll_deg,lat_deg,lon_deg,decimal_year\n0\n";
  CHECK(log_error("log_wide_header.csv", "time_s,mag_x," + wide) ==
        "log_wide_header.csv:2:2: expected 100009 fields as in the header, got 1 (the row ends "
        "before column 'mag_x')");
  CHECK(log_error("log_wide_header_missing.csv", "time," + wide) ==
        "log_wide_header_missing.csv:1: missing column 'time_s' (did you mean 'time'?); missing "
        "column 'mag_x'");
  const std::string long_name = "time_s," + std::string(1000000, 'm') + ",mag_y,mag_z\n0,1,2,3\n";
  CHECK(log_error("log_long_name.csv", long_name) ==
        "log_long_name.csv:1: missing column 'mag_x'; missing column 'heading_deg' (or give qw, "
        "qx, qy, qz); missing column 'pitch_deg' (or give qw, qx, qy, qz); missing column "
        "'roll_deg' (or give qw, qx, qy, qz); missing column 'lat_deg' (or give --lat); missing "
        "column 'lon_deg' (or give --lon); missing column 'decimal_year' (or a 'date' column, or "
        "give --date)");
}

TEST_CASE("log: a reading that overflows in the unit conversion (found by fuzzing)", "[log]") {
  // Regression: 1e307 G is finite in the file but 1e309 uT = inf in the record.
  LogOptions o;
  o.mag_unit = MagUnit::G;
  CHECK(log_error("log_mag_overflow.csv", std::string(full_header) + "0,1,2,-1e307,0,0,0,0,0,0,2026\n", o) ==
        "log_mag_overflow.csv:2:7: column 'mag_z': number out of range in uT (--mag-unit G), got -1e+307");
}
