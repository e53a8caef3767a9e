// MountingCheck (mounting.hpp): the 24 axis-aligned rotations, a rotated sensor
// named from a walk (fit with bias) and from a static log of already-calibrated
// readings (fit without bias), nothing named for a correctly mounted sensor with
// hard iron up to 1000 µT, and the shared PX4 log (misconfigured external compass,
// imported as `magcal import --preset px4` does).
#include "magcal/mounting.hpp"
#include "magcal/reference_field.hpp"

#include "log_import.hpp"
#include "log_reader.hpp"
#include "synthetic_walk.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <filesystem>
#include <random>
#include <set>
#include <string>

using namespace magcal;

TEST_CASE("axis_rotations: 24 distinct proper rotations, ArduPilot's convention", "[mounting]") {
  const auto& rots = axis_rotations();
  std::set<std::string> names;
  for (std::size_t i = 0; i < rots.size(); ++i) {
    const Matrix3<double> R = rotation_matrix<double>(rots[i]);
    CHECK((R * R.transpose() - Matrix3<double>::Identity()).norm() == Approx(0.0).margin(1e-12));
    CHECK(R.determinant() == Approx(1.0));
    names.insert(rots[i].name);
    for (std::size_t j = 0; j < i; ++j) CHECK((R - rotation_matrix<double>(rots[j])).norm() > 0.5);
  }
  CHECK(names.size() == 24);
  CHECK(std::string(rots[0].name) == "NONE");
  // ArduPilot rotate(): ROLL_180 (x, y, z) → (x, −y, −z); YAW_90 → (−y, x, z); PITCH_90 → (z, y, −x).
  const Vector3<double> v(1, 2, 3);
  const auto find = [&](const char* n) {
    for (const auto& r : rots)
      if (std::string(r.name) == n) return rotation_matrix<double>(r);
    FAIL("no rotation " << n);
    return Matrix3<double>(Matrix3<double>::Zero());
  };
  CHECK((find("ROLL_180") * v).isApprox(Vector3<double>(1, -2, -3)));
  CHECK((find("YAW_90") * v).isApprox(Vector3<double>(-2, 1, 3)));
  CHECK((find("PITCH_90") * v).isApprox(Vector3<double>(3, 2, -1)));
  CHECK(axis_map_text(rots[4]) == "x=x,y=-y,z=-z");
}

TEMPLATE_TEST_CASE("MountingCheck: a rotated sensor on a walk is named, a correct one with 1000 uT of hard iron is not",
                   "[mounting]", float, double) {
  std::mt19937 rng(21);
  test::WalkSpec w;
  w.turn_deg = 180;
  w.swing_deg = 30;
  const auto& rots = axis_rotations();
  for (double hard_iron_uT : {0.0, 400.0, 1000.0}) {
    test::SyntheticSensor sensor = test::random_sensor(rng);
    sensor.b = Vector3<double>(0.6, -0.64, 0.48) * hard_iron_uT;
    const auto walk = test::make_walk<TestType>(w, sensor, rng);
    for (std::size_t k = 0; k < rots.size(); ++k) {
      // Mounted with Rm: the sensor reads x with Rm·x = the body-frame reading.
      const Matrix3<TestType> Rt = rotation_matrix<TestType>(rots[k]).transpose();
      MountingCheck<TestType> m;
      for (Sample<TestType> s : walk) {
        s.mag_raw_uT = Rt * s.mag_raw_uT;
        m.add(s);
      }
      const MountingResult<TestType> r = m.evaluate();
      INFO("hard iron " << hard_iron_uT << " uT, mounted " << rots[k].name);
      REQUIRE(r.determined);
      if (k == 0) {
        CHECK(r.rotation == -1);
      } else {
        CHECK(r.rotation == int(k));
        CHECK(r.fit == MountingFit::with_bias);
        CHECK(r.identity_rms_uT >= 3 * r.rms_uT);
      }
    }
  }
}

TEST_CASE("MountingCheck: static log: calibrated readings are named without bias, hard iron hides it", "[mounting]") {
  std::mt19937 rng(4);
  test::WalkSpec w;
  w.turn_deg = 10;
  w.swing_deg = 1;
  test::SyntheticSensor ideal;  // an autopilot's calibrated output: no bias, unit scale
  const auto walk = test::make_walk<double>(w, ideal, rng);
  const auto& rots = axis_rotations();
  int named = 0;
  for (std::size_t k = 1; k < rots.size(); ++k) {
    const Matrix3<double> Rt = rotation_matrix<double>(rots[k]).transpose();
    MountingCheck<double> m, biased;
    for (Sample<double> s : walk) {
      s.mag_raw_uT = Rt * s.mag_raw_uT;
      m.add(s);
      s.mag_raw_uT += Vector3<double>(300, -200, 450);
      biased.add(s);
    }
    const MountingResult<double> r = m.evaluate();
    INFO("mounted " << rots[k].name);
    // A rotation that maps this field direction onto itself's neighbour can be
    // ambiguous; when one is named it must be the true one.
    if (r.rotation >= 0) {
      CHECK(r.rotation == int(k));
      CHECK(r.fit == MountingFit::without_bias);
      ++named;
    }
    CHECK(biased.evaluate().rotation == -1);
  }
  CHECK(named >= 20);
  MountingCheck<double> too_few;
  CHECK_FALSE(too_few.evaluate().determined);
}

TEST_CASE("MountingCheck: the shared PX4 log (misconfigured compass) is named ROLL_90_PITCH_270", "[mounting][real]") {
  MAGCAL_REQUIRE_SHARED();
  const std::filesystem::path prefix = test::shared_dir() / "data/real/px4/sample_log_small/sample_log_small";
  REQUIRE(std::filesystem::exists(prefix.string() + "_vehicle_magnetometer_0.csv"));
  cli::ImportSummary summary;
  const std::vector<cli::ImportedRow> rows =
      cli::merge_streams(cli::px4_preset(prefix.string(), "vehicle_magnetometer"), summary);
  REQUIRE(rows.size() > 300);
  const ReferenceField igrf = ReferenceField::load("igrf14", {(test::source_dir() / "data/magnetic").string()});
  const cli::ImportedRow& r0 = rows.front();
  const Vector3<double> field = igrf.evaluate(r0.decimal_year, r0.lat_deg, r0.lon_deg, r0.alt_m).ned_nT / 1000.0;
  MountingCheck<double> m;
  for (const cli::ImportedRow& row : rows) {
    Sample<double> s;
    s.mag_raw_uT = row.mag_uT;
    s.q_nb = row.q_nb;
    s.field_ned_uT = field;
    m.add(s);
  }
  const MountingResult<double> r = m.evaluate();
  REQUIRE(r.named() != nullptr);
  CHECK(std::string(r.named()->name) == "ROLL_90_PITCH_270");
  CHECK(r.fit == MountingFit::without_bias);
  CHECK(r.rms_uT < 0.1 * r.model_field_uT);
  CHECK(r.identity_rms_uT > 0.5 * r.model_field_uT);
  WARN("PX4: " << r.named()->name << " RMS " << r.rms_uT << " uT, as mounted " << r.identity_rms_uT
               << " uT, second best " << r.second_rms_uT << " uT, |F| " << r.model_field_uT << " uT");
}

TEST_CASE("MountingCheck: the 42 Inria phone recordings (correctly mounted) name nothing", "[mounting][real]") {
  MAGCAL_REQUIRE_SHARED();
  const std::filesystem::path dir = test::shared_dir() / "data/real/inria-phones";
  REQUIRE(std::filesystem::is_directory(dir));
  const ReferenceField igrf = ReferenceField::load("igrf14", {(test::source_dir() / "data/magnetic").string()});
  const Vector3<double> field = igrf.evaluate(2016.42, 45.218, 5.807, 220.0).ned_nT / 1000.0;
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".csv") continue;
    ++files;
    cli::LogOptions opts;
    opts.lat_deg = 45.218;
    opts.lon_deg = 5.807;
    opts.alt_m = 220.0;
    opts.decimal_year = 2016.42;
    cli::LogReader reader(e.path().string(), opts, [](const std::string&, long, const std::string&) {});
    cli::LogRecord rec;
    MountingCheck<double> m;
    while (reader.next(rec)) {
      Sample<double> s;
      s.mag_raw_uT = rec.mag_uT;
      s.q_nb = rec.q_nb;
      s.field_ned_uT = field;
      m.add(s);
    }
    INFO(e.path().filename().string());
    const MountingResult<double> r = m.evaluate();
    CHECK(r.determined);
    CHECK(r.rotation == -1);
  }
  CHECK(files == 42);
}
