// magcal import, run as a program: PX4 and BROAD presets on the real files, the
// generic mapping on a synthetic ENU phone log, summary text, exact errors and
// exit codes, and no output written on failure.
#include "cli_support.hpp"
#include "import_test_support.hpp"

#include <magcal/frames.hpp>


#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

using magcal::test::CliRun;
using magcal::test::run_cli;
using magcal::test::scratch_dir;
using magcal::test::slurp;

namespace {

std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(slurp(path));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    std::string x;
    while (std::getline(ls, x, ',')) f.push_back(x);
    rows.push_back(f);
  }
  return rows;
}

const char* import_header =
    "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,decimal_year,qw,qx,qy,qz";

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

}  // namespace

TEST_CASE("magcal import --preset px4 on the real sample log", "[cli][import][px4][real]") {
  MAGCAL_REQUIRE_SHARED();
  const std::string prefix = (magcal::test::shared_dir() / "data/real/px4/sample_log_small/sample_log_small").string();
  const std::string out = (scratch_dir("cli-import") / "px4.csv").string();
  const CliRun r = run_cli("import --preset px4 --ulog-prefix '" + prefix + "' -o '" + out + "'");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(contains(r.err, "magcal import: 318 samples written to " + out + "\n"));
  CHECK(contains(r.err, "  mag: 319 rows (PX4 vehicle_magnetometer), 20.310847 .. 26.810846 s"));
  CHECK(contains(r.err, "  attitude: 1298 rows (PX4 vehicle_attitude)"));
  CHECK(contains(r.err, "  position: 32 rows (PX4 vehicle_gps_position_0)"));
  CHECK(contains(r.err, "  dropped mag samples: 1 before the first attitude sample, 0 after the last, 0 inside attitude gaps\n"));
  CHECK(contains(r.err, "date from UTC column 'time_utc_usec': 2021-04-21T06:30:58 UTC, decimal year 2021.30"));
  const auto rows = read_csv(out);
  REQUIRE(rows.size() == 319);  // header + 318
  CHECK(slurp(out).rfind(std::string(import_header) + "\n", 0) == 0);
  CHECK(rows[1][0] == "20.470848");
  CHECK(rows[1][1] == "43.5125");  // 0.435125 G
  const double heading = std::stod(rows[1][4]);
  CHECK(heading > 13.0);  // +13.x°: body → NED (the inverse convention gives −13.x°)
  CHECK(heading < 13.9);
  CHECK(rows[1][10].rfind("2021.30", 0) == 0);
  CHECK(std::stod(rows[1][7]) == Approx(63.4170622).epsilon(1e-9));

  // the external mag through sensor_mag_1
  const CliRun s = run_cli("import --preset px4 --ulog-prefix '" + prefix + "' --mag-topic sensor_mag_1 -q -o '" + out + "'");
  CHECK(s.code == 0);
  CHECK(s.err.empty());
  CHECK(read_csv(out).size() == 7);
}

TEST_CASE("magcal import --preset broad on a real BROAD file", "[cli][import][broad][real]") {
  MAGCAL_REQUIRE_SHARED();
  const std::string file = (magcal::test::shared_dir() / "data/real/broad/broad_02_undisturbed_slow_rotation_B.csv").string();
  const std::string out = (scratch_dir("cli-import") / "broad02.csv").string();
  const CliRun r = run_cli("import --preset broad '" + file + "' -o '" + out + "'");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(contains(r.err, "magcal import: 51534 samples written to"));
  CHECK(contains(r.err, "position from stream; date from column 'decimal_year': decimal year 2021.000000\n"));
  const auto rows = read_csv(out);
  REQUIRE(rows.size() == 51535);
  // first data row of the file: 4.31550,-0.4841,-15.7077,41.5066,95.8276,0.1618,0.3150,...,0.6702476,...
  CHECK(rows[1][0] == "4.315500");
  CHECK(rows[1][1] == "-0.4841");
  CHECK(rows[1][3] == "41.5066");
  CHECK(std::stod(rows[1][4]) == Approx(95.8276).margin(2e-4));
  CHECK(std::stod(rows[1][11]) == Approx(0.6702476).margin(2e-7));
}

TEST_CASE("magcal import maps a synthetic ENU phone log", "[cli][import][generic]") {
  const auto log = magcal::test::write_phone_log("cli");
  const std::string out = (scratch_dir("cli-import") / "phone.csv").string();
  const CliRun r = run_cli("import --mag '" + log.mag_file + "' --attitude '" + log.attitude_file +
                    "' --mag-columns t=timestamp_ms,x=mx,y=my,z=mz"
                    " --attitude-columns t=timestamp_ms,qw=rv_w,qx=rv_x,qy=rv_y,qz=rv_z --time-unit ms"
                    " --attitude-frame enu --attitude-of sensor --axis-map x=y,y=x,z=-z"
                    " --lat 51.08 --lon -114.13 --alt 1100 --date 2026-06-01 -o '" + out + "'");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(contains(r.err, "magcal import: 200 samples written to"));
  CHECK(contains(r.err, "1 rows out of time order (sorted)"));
  CHECK(contains(r.err, "  dropped mag samples: 5 before the first attitude sample, 6 after the last, 0 inside attitude gaps\n"));
  CHECK(contains(r.err, "position from constants; date from --date: decimal year 2026.413699\n"));
  const auto rows = read_csv(out);
  REQUIRE(rows.size() == 201);
  double worst_mag = 0, worst_q = 0, worst_h = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& f = rows[i];
    REQUIRE(f.size() == 15);
    const double t = std::round((std::stod(f[0]) - log.t0_ms * 1e-3) * 1e3) * 1e-3;  // the exact ms
    const Eigen::Vector3d mag(std::stod(f[1]), std::stod(f[2]), std::stod(f[3]));
    worst_mag = std::max(worst_mag, (mag - log.field_body_uT(t)).cwiseAbs().maxCoeff());
    const Eigen::Quaterniond q(std::stod(f[11]), std::stod(f[12]), std::stod(f[13]), std::stod(f[14]));
    const Eigen::Quaterniond truth = magcal::test::PhoneLog::q_nb(t);
    worst_q = std::max(worst_q, q.normalized().angularDistance(truth));
    const auto e = magcal::euler_from_quaternion(truth);
    worst_h = std::max(worst_h, std::abs(magcal::wrap_180_deg(std::stod(f[4]) - magcal::rad_to_deg(e.heading_rad))));
    CHECK(f[7] == "51.08000000");
  }
  INFO("worst mag " << worst_mag << " uT, attitude " << worst_q << " rad, heading " << worst_h << " deg");
  // Unix-ms times become double seconds near 1.7e9 s (ulp 2.4e-7 s), so the slerp
  // fraction between 10 ms attitude samples is off by up to ~2.4e-5: at 40 deg/s that
  // is <= 2e-7 rad (0.24 us of timing). On top: 4 printed decimals for mag and angles.
  CHECK(worst_mag <= 5e-5 + 52.0 * 3e-7);
  CHECK(worst_q < 3e-7);
  CHECK(worst_h <= 5e-5 + magcal::rad_to_deg(3e-7));
}

TEST_CASE("magcal import: exact errors, exit codes, no output on failure", "[cli][import][errors]") {
  const auto log = magcal::test::write_phone_log("clierr");
  const std::string out = (scratch_dir("cli-import") / "kept.csv").string();
  magcal::test::write_tmp("cli-import/kept.csv", "old\n");
  const std::string base = "import --mag '" + log.mag_file + "' --attitude '" + log.attitude_file +
                           "' --attitude-columns t=timestamp_ms,qw=rv_w,qx=rv_x,qy=rv_y,qz=rv_z --time-unit ms"
                           " --attitude-frame enu -o '" + out + "'";
  const std::string mag_ok = " --mag-columns t=timestamp_ms,x=mx,y=my,z=mz";
  struct Case {
    std::string args;
    int code;
    std::string err;
  } cases[] = {
      {base + mag_ok + " --attitude-of sensor --axis-map x=y,y=y,z=z --lat 1 --lon 2 --alt 0 --date 2025.0", 2,
       "magcal: error: --axis-map: input axis 'y' is used twice (each of x, y, z must appear once on the right)\n"},
      {base + mag_ok + " --attitude-of sensor --axis-map x=x,y=y,z=-z --lat 1 --lon 2 --alt 0 --date 2025.0", 2,
       "magcal: error: --axis-map x=x,y=y,z=-z is a reflection (det -1): with --attitude-of sensor it must be a rotation\n"},
      {base + " --mag-columns t=timestamp_ms,w=mx --lat 1 --lon 2 --alt 0 --date 2025.0", 2,
       "magcal: error: unknown key 'w' in --mag-columns (valid keys: t, x, y, z)\n"},
      {base + " --mag-columns t=timestamp_ms,x=mx,y=my --lat 1 --lon 2 --alt 0 --date 2025.0", 2,
       "magcal: error: --mag-columns needs t, x, y, z; missing 'z'\n"},
      {base + mag_ok + " --lat 1 --lon 2", 2,
       "magcal: error: no position stream: give --position FILE, or the constants --lat, --lon, --alt and --date "
       "(missing: --alt, --date)\n"},
      {base + mag_ok + " --mag-unit T --lat 1 --lon 2 --alt 0 --date 2025.0", 2,
       "magcal: error: --mag-unit: expected uT, nT, mG or G, got 'T'\n"},
      {base + " --mag-columns t=timestamp_ms,x=MX,y=my,z=mz --lat 1 --lon 2 --alt 0 --date 2025.0", 3,
       "magcal: error: " + log.mag_file + ":1: missing column 'MX' (--mag-columns x=MX) (did you mean 'mx'?)\n"},
      {"import --preset px4 --ulog-prefix x --mag-columns t=a -o '" + out + "'", 2,
       "magcal: error: --mag-columns cannot be used with --preset px4 (the preset fixes the files, columns and units)\n"},
      {"import --preset broad x.csv --ulog-prefix p -o '" + out + "'", 2,
       "magcal: error: --ulog-prefix needs --preset px4\n"},
      {"import --preset ardupilot -o '" + out + "'", 2, "magcal: error: --preset: expected px4 or broad, got 'ardupilot'\n"},
      {"import --mag a.csv -o '" + out + "'", 2,
       "magcal: error: generic import needs --mag FILE, --attitude FILE, --mag-columns and --attitude-columns, or a "
       "--preset (missing: --attitude, --mag-columns, --attitude-columns)\n"},
  };
  for (const auto& c : cases) {
    const CliRun r = run_cli(c.args);
    INFO(c.args);
    CHECK(r.code == c.code);
    CHECK(r.err == c.err);
    CHECK(slurp(out) == "old\n");
  }
}
