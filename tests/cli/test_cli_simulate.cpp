// Runs the built `magcal simulate` and checks its files.
#include "cmd_simulate.hpp"
#include "cli_support.hpp"

#include <magcal/date.hpp>
#include <magcal/frames.hpp>
#include <magcal/reference_field.hpp>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>

#ifdef MAGCAL_CLI

namespace fs = std::filesystem;

using magcal::test::fresh_dir;
using magcal::test::run_cli;
using magcal::test::slurp;

namespace {

std::vector<std::vector<double>> read_rows(const fs::path& p, std::string& header) {
  std::ifstream f(p);
  std::getline(f, header);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(f, line)) {
    std::vector<double> r;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) r.push_back(std::stod(cell));
    rows.push_back(r);
  }
  return rows;
}

}  // namespace

TEST_CASE("magcal simulate: same seed same bytes, different seed different", "[cli][simulate]") {
  const fs::path d = fresh_dir("cli_simulate_determinism");
  const std::string common = "simulate --scenario pocket --duration-s 4 --field-ned-uT 16.3,0,52.6 ";
  REQUIRE(run_cli(common + "--seed 5 -o " + (d / "a.csv").string() + " --truth " + (d / "a.json").string(), d / "err") == 0);
  REQUIRE(run_cli(common + "--seed 5 -o " + (d / "b.csv").string() + " --truth " + (d / "b.json").string(), d / "err") == 0);
  REQUIRE(run_cli(common + "--seed 6 -o " + (d / "c.csv").string(), d / "err") == 0);
  CHECK(slurp(d / "a.csv") == slurp(d / "b.csv"));
  CHECK(slurp(d / "a.json") == slurp(d / "b.json"));
  CHECK(slurp(d / "a.csv") != slurp(d / "c.csv"));
  // No temporary files are left behind.
  int files = 0;
  for (const auto& e : fs::directory_iterator(d)) files += e.path().filename() != "err";
  CHECK(files == 5);
}

TEST_CASE("magcal simulate: CSV columns and the truth reproduce the readings", "[cli][simulate]") {
  const fs::path d = fresh_dir("cli_simulate_truth");
  REQUIRE(run_cli("simulate --scenario dangling --seed 9 --duration-s 6 --noise-uT 0 --heading-noise-deg 0 "
                  "--attitude-noise-deg 0 --field-ned-uT 16.3,1.5,52.6 --lat 51.08 --lon -114.13 --alt 1100 "
                  "--date 2026-06-01 -o " + (d / "log.csv").string() + " --truth " + (d / "truth.json").string(),
                  d / "err") == 0);
  std::string header;
  const auto rows = read_rows(d / "log.csv", header);
  CHECK(header == "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,"
                  "decimal_year,qw,qx,qy,qz");
  REQUIRE(rows.size() == 300);
  const nlohmann::json truth = nlohmann::json::parse(slurp(d / "truth.json"));
  CHECK(truth["seed"] == 9);
  CHECK(truth["trajectory"]["scenario"] == "dangling");
  Eigen::Matrix3d soft;
  Eigen::Vector3d bias, field;
  for (int i = 0; i < 3; ++i) {
    bias(i) = truth["calibration"]["bias_uT"][i];
    field(i) = truth["reference_field"]["field_ned_uT"][i];
    for (int j = 0; j < 3; ++j) soft(i, j) = truth["calibration"]["soft_iron"][i][j];
  }
  CHECK(field == Eigen::Vector3d(16.3, 1.5, 52.6));
  double max_err = 0, max_euler = 0;
  for (const auto& r : rows) {
    REQUIRE(r.size() == 15);
    CHECK(r[4] >= 0.0);
    CHECK(r[4] < 360.0);
    CHECK(r[7] == 51.08);
    CHECK(r[8] == -114.13);
    CHECK(r[9] == 1100.0);
    CHECK(r[10] == Approx(magcal::decimal_year(2026, 6, 1)).margin(1e-9));
    const Eigen::Quaterniond q(r[11], r[12], r[13], r[14]);
    const Eigen::Vector3d raw(r[1], r[2], r[3]);
    // calibrated = soft_iron · (raw − bias) equals the model field rotated into the body.
    const Eigen::Vector3d h_b = magcal::rotation_ned_to_body(q) * field;
    max_err = std::max(max_err, (soft * (raw - bias) - h_b).cwiseAbs().maxCoeff());
    // The Euler columns agree with the quaternion columns.
    const Eigen::Quaterniond qe = magcal::quaternion_from_euler(magcal::EulerAngles<double>{
        magcal::deg_to_rad(r[4]), magcal::deg_to_rad(r[5]), magcal::deg_to_rad(r[6])});
    max_euler = std::max(max_euler, qe.angularDistance(q));
  }
  CHECK(max_err < 1e-5);     // print precision: 1e-6 µT, 1e-9 quaternion
  CHECK(max_euler < 1e-6);   // rad
}

TEST_CASE("magcal simulate: bad input fails cleanly and writes nothing", "[cli][simulate]") {
  const fs::path d = fresh_dir("cli_simulate_errors");
  const std::string out = " -o " + (d / "x.csv").string() + " --truth " + (d / "x.json").string();
  CHECK(run_cli("simulate --scenario walk --seed 1" + out, d / "err") == 2);
  CHECK(run_cli("simulate --scenario dangling --disturbance 1,2,3" + out, d / "err") == 2);
  CHECK(slurp(d / "err").find("--disturbance '1,2,3'") != std::string::npos);
  CHECK(run_cli("simulate --scenario dangling --disturbance 1,x,0,0,20" + out, d / "err") == 2);
  CHECK(slurp(d / "err").find("DURATION_S") != std::string::npos);
  CHECK(run_cli("simulate --scenario dangling --date 2026-13-01" + out, d / "err") == 2);
  CHECK(run_cli("simulate --scenario dangling --field-ned-uT 16,0" + out, d / "err") == 2);
  CHECK(!fs::exists(d / "x.csv"));
  CHECK(!fs::exists(d / "x.json"));
  CHECK(run_cli("simulate --scenario dangling -o " + (d / "missing" / "x.csv").string(), d / "err") == 6);
  CHECK(slurp(d / "err").find("magcal: error: ") == 0);
}

#endif  // MAGCAL_CLI

TEST_CASE("parse_disturbance reads transient and persistent disturbances", "[cli][simulate]") {
  using magcal::cli::parse_disturbance;
  const magcal::Disturbance car = parse_disturbance("5, 4, 0, 20, 0");
  CHECK(car.t_start_s == 5.0);
  CHECK(car.duration_s == 4.0);
  CHECK_FALSE(car.persistent);
  CHECK_FALSE(car.in_body_frame);
  CHECK(car.field_uT == Eigen::Vector3d(0, 20, 0));
  const magcal::Disturbance lift = parse_disturbance("12,inf,10,0,-2.5,body");
  CHECK(lift.persistent);
  CHECK(lift.in_body_frame);
  CHECK(lift.field_uT == Eigen::Vector3d(10, 0, -2.5));
  CHECK_THROWS_WITH(parse_disturbance("1,2,3,4,5,up"), Catch::Contains("'ned' or 'body'"));
  CHECK_THROWS_WITH(parse_disturbance("1,-2,3,4,5"), Catch::Contains("> 0"));
  CHECK_THROWS_WITH(parse_disturbance("1,2,3,nan,5"), Catch::Contains("finite number"));
}

#ifdef MAGCAL_CLI
TEST_CASE("magcal simulate: the earth field comes from the model at the location and date", "[cli][simulate]") {
  const fs::path d = fresh_dir("cli_simulate_model");
  const std::string out = " -o " + (d / "m.csv").string() + " --truth " + (d / "m.json").string();
  REQUIRE(run_cli("simulate --scenario dangling --seed 2 --duration-s 1 --lat 51.08 --lon -114.13 --alt 1100 "
                  "--date 2026-06-01 --model wmm2025" + out, d / "err") == 0);
  const nlohmann::json truth = nlohmann::json::parse(slurp(d / "m.json"));
  const magcal::ReferenceField model =
      magcal::ReferenceField::load("wmm2025", {(magcal::test::source_dir() / "data" / "magnetic").string()});
  const magcal::FieldValue v = model.evaluate(magcal::decimal_year(2026, 6, 1), 51.08, -114.13, 1100.0);
  for (int i = 0; i < 3; ++i)
    CHECK(truth["reference_field"]["field_ned_uT"][i].get<double>() == Approx(v.ned_nT(i) * 1e-3).margin(1e-12));
  CHECK(truth["reference_field"]["model"] == model.name());
  CHECK(truth["reference_field"]["declination_deg"].get<double>() == Approx(v.declination_deg).margin(1e-9));
  CHECK(truth["reference_field"]["inclination_deg"].get<double>() == Approx(v.inclination_deg).margin(1e-9));
  // Calgary: a strong, steep field.
  CHECK(v.total_nT == Approx(55000).margin(2000));

  fs::remove(d / "m.csv");
  fs::remove(d / "m.json");
  CHECK(run_cli("simulate --scenario dangling --model no_such_model" + out, d / "err") == 4);
  CHECK(slurp(d / "err").find("no_such_model") != std::string::npos);
  CHECK(run_cli("simulate --scenario dangling --model wmm2025 --date 2035-01-01" + out, d / "err") == 4);
  CHECK(!fs::exists(d / "m.csv"));
  CHECK(!fs::exists(d / "m.json"));
  CHECK(run_cli("simulate --scenario dangling --duration-s 1 --model wmm2025 --date 2035-01-01 --allow-extrapolation" + out,
                d / "err") == 0);
  CHECK(slurp(d / "err").find("warning") != std::string::npos);
}
#endif  // MAGCAL_CLI

#ifdef MAGCAL_CLI
TEST_CASE("data/samples/dangling_walk.csv is what its README command makes", "[cli][simulate]") {
  const fs::path d = fresh_dir("cli_simulate_sample");
  const fs::path samples = magcal::test::source_dir() / "data" / "samples";
  REQUIRE(run_cli("simulate --scenario dangling --seed 2026 --duration-s 60 --rate-hz 50 --heading-turn-deg 90 "
                  "--initial-heading-deg 20 --lat 51.08 --lon -114.13 --alt 1100 --date 2026-06-01 --model wmm2025 "
                  "-o " + (d / "s.csv").string() + " --truth " + (d / "s.json").string(),
                  d / "err") == 0);
  CHECK(slurp(d / "s.csv") == slurp(samples / "dangling_walk.csv"));
  CHECK(slurp(d / "s.json") == slurp(samples / "dangling_walk.truth.json"));
  CHECK(slurp(samples / "README.md").find("--seed 2026 --duration-s 60") != std::string::npos);
}
#endif  // MAGCAL_CLI

#ifdef MAGCAL_CLI
TEST_CASE("magcal simulate --attitude-columns selects Euler or quaternion columns", "[cli][simulate]") {
  const fs::path d = fresh_dir("cli_simulate_columns");
  const std::string common = "simulate --scenario tumble --duration-s 1 --field-ned-uT 16.3,0,52.6 --seed 4 ";
  REQUIRE(run_cli(common + "--attitude-columns euler -o " + (d / "e.csv").string(), d / "err") == 0);
  REQUIRE(run_cli(common + "--attitude-columns quaternion -o " + (d / "q.csv").string(), d / "err") == 0);
  CHECK(run_cli(common + "--attitude-columns matrix -o " + (d / "m.csv").string(), d / "err") == 2);
  std::string he, hq;
  const auto re = read_rows(d / "e.csv", he);
  const auto rq = read_rows(d / "q.csv", hq);
  CHECK(he == "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,decimal_year");
  CHECK(hq == "time_s,mag_x,mag_y,mag_z,lat_deg,lon_deg,alt_m,decimal_year,qw,qx,qy,qz");
  REQUIRE(re.size() == 50);
  REQUIRE(rq.size() == 50);
  for (std::size_t k = 0; k < re.size(); ++k) {
    CHECK(re[k].size() == 11);
    CHECK(rq[k].size() == 12);
    CHECK(re[k][1] == rq[k][1]);  // same readings
  }
}
#endif  // MAGCAL_CLI
