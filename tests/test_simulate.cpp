#include "magcal/simulate.hpp"
#include "test_support.hpp"

#include <algorithm>
#include <cstring>
#include <numeric>

using namespace magcal;

namespace {

const Eigen::Vector3d kCalgary(16.3, 0.0, 52.6);  // µT, Calgary-like (N, E, D)

SimConfig config_for(Scenario s) {
  SimConfig c;
  c.trajectory = default_trajectory(s);
  return c;
}

/// Exact byte comparison of two logs' sample arrays.
bool same_bytes(const SimLog& a, const SimLog& b) {
  if (a.samples.size() != b.samples.size()) return false;
  for (std::size_t k = 0; k < a.samples.size(); ++k) {
    const SimSample &x = a.samples[k], &y = b.samples[k];
    if (std::memcmp(x.mag_raw_uT.data(), y.mag_raw_uT.data(), 3 * sizeof(double)) != 0 ||
        std::memcmp(x.q_ref.coeffs().data(), y.q_ref.coeffs().data(), 4 * sizeof(double)) != 0 ||
        std::memcmp(x.q_true.coeffs().data(), y.q_true.coeffs().data(), 4 * sizeof(double)) != 0 ||
        x.time_s != y.time_s)
      return false;
  }
  return true;
}

struct Spans {
  double heading_deg, pitch_deg, roll_deg;
};

/// Spans (max − min) of the unwrapped Euler heading, pitch and roll of the true attitude.
Spans euler_spans(const SimLog& log) {
  double hmin = 1e9, hmax = -1e9, pmin = 1e9, pmax = -1e9, rmin = 1e9, rmax = -1e9;
  double prev = 0, unwrapped = 0;
  for (std::size_t k = 0; k < log.samples.size(); ++k) {
    const EulerAngles<double> e = euler_from_quaternion(log.samples[k].q_true);
    const double h = rad_to_deg(e.heading_rad);
    unwrapped = k == 0 ? h : unwrapped + wrap_180_deg(h - prev);
    prev = h;
    hmin = std::min(hmin, unwrapped); hmax = std::max(hmax, unwrapped);
    pmin = std::min(pmin, rad_to_deg(e.pitch_rad)); pmax = std::max(pmax, rad_to_deg(e.pitch_rad));
    rmin = std::min(rmin, rad_to_deg(e.roll_rad)); rmax = std::max(rmax, rad_to_deg(e.roll_rad));
  }
  return {hmax - hmin, pmax - pmin, rmax - rmin};
}

}  // namespace

TEST_CASE("splitmix64 and xoshiro256** match the reference implementations", "[simulate]") {
  // splitmix64 from state 0: the published first outputs.
  std::uint64_t st = 0;
  CHECK(splitmix64(st) == 0xe220a8397b1dcdafULL);
  CHECK(splitmix64(st) == 0x6e789e6aa1b965f4ULL);
  CHECK(splitmix64(st) == 0x06c45d188009454fULL);
  // xoshiro256** seeded from splitmix64(42), values of Vigna's C code (ported to Python).
  SimRng rng(42);
  const std::uint64_t expected[5] = {0x15780b2e0c2ec716ULL, 0x6104d9866d113a7eULL, 0xae17533239e499a1ULL,
                                     0xecb8ad4703b360a1ULL, 0xfde6dc7fe2ec5e64ULL};
  for (std::uint64_t e : expected) CHECK(rng.next_u64() == e);
}

TEST_CASE("SimRng deviates have the right moments", "[simulate]") {
  SimRng rng(7);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0, umin = 1, umax = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    su += u; umin = std::min(umin, u); umax = std::max(umax, u);
    const double z = rng.normal();
    sn += z; sn2 += z * z;
  }
  CHECK(umin >= 0.0);
  CHECK(umax < 1.0);
  CHECK(su / n == Approx(0.5).margin(0.005));
  CHECK(sn / n == Approx(0.0).margin(0.01));
  CHECK(sn2 / n == Approx(1.0).margin(0.01));
  CHECK(rng.normal(0.0) == 0.0);
}

TEST_CASE("random_sensor_errors stays in the issue's ranges", "[simulate]") {
  SimRng rng(3);
  const SensorErrorRanges r;
  int negative = 0;
  for (int i = 0; i < 300; ++i) {
    const SensorErrors e = random_sensor_errors(rng, r);
    for (int a = 0; a < 3; ++a) {
      CHECK(std::abs(e.hard_iron_uT(a)) >= 10.0);
      CHECK(std::abs(e.hard_iron_uT(a)) < 60.0);
      negative += e.hard_iron_uT(a) < 0;
      CHECK(e.scale(a) >= 0.85);
      CHECK(e.scale(a) < 1.15);
      CHECK(e.misalignment.row(a).norm() == Approx(1.0).epsilon(1e-14));
    }
    CHECK((e.soft_iron - e.soft_iron.transpose()).norm() == 0.0);
    CHECK(e.soft_iron.diagonal() == Eigen::Vector3d::Ones());
    CHECK((e.soft_iron - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 0.03);
    // Non-orthogonality: angle between sensing axes within 90° ± 1.15° (+ a little for z's two tilts).
    const double xy = rad_to_deg(std::acos(e.misalignment.row(0).dot(e.misalignment.row(1))));
    CHECK(std::abs(xy - 90.0) < 1.15);
    CHECK(e.noise_uT == 0.3);
    CHECK(e.calibration().fit == FitKind::affine);
  }
  CHECK(negative > 300);  // about half of 900 signs
  CHECK(negative < 600);
}

TEST_CASE("no soft iron: diagonal truth with the paper's scale factors", "[simulate]") {
  SimRng a(11), b(11);
  SensorErrorRanges r;
  r.soft_iron = false;
  const SensorErrors diag = random_sensor_errors(a, r);
  const SensorErrors full = random_sensor_errors(b, SensorErrorRanges{});
  CHECK(diag.hard_iron_uT == full.hard_iron_uT);  // same draws for b and γ
  CHECK(diag.scale == full.scale);
  const Calibration<double> cal = diag.calibration();
  CHECK(cal.fit == FitKind::diagonal);
  CHECK((cal.scale() - diag.scale).norm() < 1e-14);
  CHECK(cal.bias_uT == diag.hard_iron_uT);
}

TEST_CASE("simulate is deterministic: same seed same bytes, different seed different", "[simulate]") {
  SimConfig c = config_for(Scenario::dangling);
  c.trajectory.duration_s = 10;
  const SimLog a = simulate(c, kCalgary, 1234);
  const SimLog b = simulate(c, kCalgary, 1234);
  const SimLog d = simulate(c, kCalgary, 1235);
  REQUIRE(a.samples.size() == 500);
  CHECK(same_bytes(a, b));
  CHECK_FALSE(same_bytes(a, d));
  CHECK(a.sensor.hard_iron_uT != d.sensor.hard_iron_uT);
  // The sensor errors depend on the seed only, not on the trajectory length.
  c.trajectory.duration_s = 3;
  CHECK(simulate(c, kCalgary, 1234).sensor.hard_iron_uT == a.sensor.hard_iron_uT);
}

TEST_CASE("noise off: the rotated reference field through the truth model reproduces raw", "[simulate]") {
  for (Scenario s : {Scenario::handheld, Scenario::dangling, Scenario::pocket, Scenario::tumble,
                     Scenario::validation}) {
    SimConfig c = config_for(s);
    c.ranges.noise_uT = 0;
    c.reference = ReferenceErrors::none();
    const SimLog log = simulate(c, kCalgary, 99);
    const Calibration<double> cal = log.truth_calibration();
    const Eigen::Matrix3d D = log.sensor.distortion();
    const std::vector<Sample<double>> samples = to_samples(log, true);
    double max_raw = 0, max_cal = 0, max_ref = 0;
    for (std::size_t k = 0; k < log.samples.size(); ++k) {
      const SimSample& x = log.samples[k];
      const Eigen::Vector3d h_b = rotation_ned_to_body(x.q_true) * kCalgary;
      max_raw = std::max(max_raw, (D * h_b + log.sensor.hard_iron_uT - x.mag_raw_uT).cwiseAbs().maxCoeff());
      max_cal = std::max(max_cal, (cal.apply(x.mag_raw_uT) - samples[k].field_body_uT()).cwiseAbs().maxCoeff());
      max_ref = std::max(max_ref, (x.q_ref.coeffs() - x.q_true.coeffs()).cwiseAbs().maxCoeff());
    }
    INFO(to_string(s));
    CHECK(max_raw < 1e-12);
    CHECK(max_cal < 1e-12);
    CHECK(max_ref < 1e-15);
  }
}

TEST_CASE("sensor noise has the configured sigma", "[simulate]") {
  SimConfig c = config_for(Scenario::dangling);
  const SimLog noisy = simulate(c, kCalgary, 5);
  c.sensor = noisy.sensor;
  c.sensor->noise_uT = 0;
  const SimLog clean = simulate(c, kCalgary, 5);
  double s2 = 0;
  for (std::size_t k = 0; k < noisy.samples.size(); ++k)
    s2 += (noisy.samples[k].mag_raw_uT - clean.samples[k].mag_raw_uT).squaredNorm();
  const double sigma = std::sqrt(s2 / (3.0 * static_cast<double>(noisy.samples.size())));
  CHECK(sigma == Approx(0.3).epsilon(0.03));
}

TEST_CASE("reference errors: heading bias, drift and noise, tilt noise", "[simulate]") {
  SimConfig c = config_for(Scenario::dangling);
  c.reference = ReferenceErrors{1.0, 3.0, 0.01, 0.5};
  const SimLog log = simulate(c, kCalgary, 8);
  double sh = 0, sh2 = 0, sp2 = 0, sr2 = 0;
  const double n = static_cast<double>(log.samples.size());
  for (const SimSample& s : log.samples) {
    const EulerAngles<double> et = euler_from_quaternion(s.q_true), er = euler_from_quaternion(s.q_ref);
    const double dh = rad_to_deg(wrap_pi(er.heading_rad - et.heading_rad)) - 0.01 * s.time_s;
    sh += dh; sh2 += dh * dh;
    sp2 += std::pow(rad_to_deg(er.pitch_rad - et.pitch_rad), 2);
    sr2 += std::pow(rad_to_deg(wrap_pi(er.roll_rad - et.roll_rad)), 2);
  }
  const double mean = sh / n;
  CHECK(mean == Approx(3.0).margin(0.05));
  CHECK(std::sqrt(sh2 / n - mean * mean) == Approx(1.0).epsilon(0.05));
  // Tilt: σ 0.5° about north and east each, seen as pitch and roll errors of ≈ 0.5°.
  CHECK(std::sqrt(sp2 / n) == Approx(0.5).epsilon(0.1));
  CHECK(std::sqrt(sr2 / n) == Approx(0.5).epsilon(0.1));
}

TEST_CASE("dangling covers the configured turn and swing", "[simulate]") {
  SimConfig c = config_for(Scenario::dangling);
  c.trajectory.heading_turn_deg = 90;
  c.trajectory.swing_deg = 15;
  const Spans sp = euler_spans(simulate(c, kCalgary, 1));
  CHECK(sp.heading_deg == Approx(90 + 2 * 2.0).margin(1.0));  // turn + the ±2° step wobble
  CHECK(sp.pitch_deg == Approx(15).margin(0.5));
  CHECK(sp.roll_deg == Approx(15).margin(1.0));
}

TEST_CASE("handheld: rectangular loops, tilt changed per loop pair", "[simulate]") {
  SimConfig c = config_for(Scenario::handheld);
  c.trajectory.heading_wobble_deg = 0;
  const SimLog log = simulate(c, kCalgary, 1);
  const Spans sp = euler_spans(log);
  CHECK(sp.heading_deg == Approx(15 * 90.0).margin(0.5));  // 4 loops, 15 corners
  CHECK(sp.pitch_deg == Approx(20).margin(0.5));
  CHECK(sp.roll_deg == Approx(20).margin(0.5));
  // First loop pair level, second tilted by (20°, 20°): check mid-side samples.
  const auto at = [&](double t) { return euler_from_quaternion(log.samples[static_cast<std::size_t>(t * 50)].q_true); };
  CHECK(rad_to_deg(at(15).pitch_rad) == Approx(0).margin(1e-9));
  CHECK(rad_to_deg(at(75).pitch_rad) == Approx(20).margin(1e-9));
  CHECK(rad_to_deg(at(75).roll_rad) == Approx(20).margin(1e-9));
  CHECK(rad_to_deg(at(3.75).heading_rad) == Approx(0).margin(1e-9));
  CHECK(rad_to_deg(at(11.25).heading_rad) == Approx(90).margin(1e-9));  // second side
  CHECK(rad_to_deg(at(18.75).heading_rad) == Approx(180).margin(1e-9));
}

TEST_CASE("pocket: near vertical, pitch 80 deg +- swing through vertical, quaternions throughout", "[simulate]") {
  SimConfig c = config_for(Scenario::pocket);
  const SimLog log = simulate(c, kCalgary, 1);
  // Extended pitch of body x measured in the vertical plane of the walking
  // direction: beyond 90° the nose points backwards (Euler would flip).
  double mn = 1e9, mx = -1e9, mean = 0;
  for (const SimSample& s : log.samples) {
    const Eigen::Matrix3d R = s.q_true.toRotationMatrix();
    const Eigen::Vector3d x = R.col(0);
    const Eigen::Vector3d y = R.col(1);
    // Walking direction: horizontal, perpendicular to the leg-swing axis (≈ body y, roll small).
    const Eigen::Vector3d fwd = Eigen::Vector3d(y.y(), -y.x(), 0).normalized();
    const double p = rad_to_deg(std::atan2(-x.z(), x.dot(fwd)));
    mn = std::min(mn, p); mx = std::max(mx, p); mean += p;
  }
  mean /= static_cast<double>(log.samples.size());
  CHECK(mean == Approx(80).margin(1.0));
  CHECK(mn == Approx(60).margin(1.0));
  CHECK(mx == Approx(100).margin(1.0));
  // Every quaternion is a unit quaternion; no NaN anywhere.
  for (const SimSample& s : log.samples) {
    CHECK(std::abs(s.q_true.norm() - 1.0) < 1e-12);
    CHECK(s.mag_raw_uT.allFinite());
  }
}

TEST_CASE("tumble covers the sphere", "[simulate]") {
  const SimLog log = simulate(config_for(Scenario::tumble), kCalgary, 1);
  // Bin the field direction in the body frame over the 24 cells of a cube
  // (6 faces × 4 quadrants) and require all to be visited, each ≥ 1.5 %.
  std::vector<int> bins(24, 0);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const SimSample& s : log.samples) {
    const Eigen::Vector3d u = s.field_body_uT.normalized();
    mean += u;
    int axis = 0;
    u.cwiseAbs().maxCoeff(&axis);
    const int face = 2 * axis + (u(axis) < 0 ? 1 : 0);
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    bins[static_cast<std::size_t>(4 * face + (u(a) < 0 ? 1 : 0) + (u(b) < 0 ? 2 : 0))]++;
  }
  mean /= static_cast<double>(log.samples.size());
  const int n = static_cast<int>(log.samples.size());
  for (int b : bins) CHECK(b > n * 15 / 1000);
  CHECK(mean.norm() < 0.15);
}

TEST_CASE("validation walk: 8 headings 45 deg apart with small tilt", "[simulate]") {
  SimConfig c = config_for(Scenario::validation);
  c.trajectory.heading_wobble_deg = 0;
  const SimLog log = simulate(c, kCalgary, 1);
  const Spans sp = euler_spans(log);
  CHECK(sp.heading_deg == Approx(315).margin(0.5));
  CHECK(sp.pitch_deg == Approx(10).margin(0.5));
  CHECK(sp.roll_deg == Approx(10).margin(0.5));
  for (int k = 0; k < 8; ++k) {
    const double t = (k + 0.5) * 10.0;
    const EulerAngles<double> e = euler_from_quaternion(log.samples[static_cast<std::size_t>(t * 50)].q_true);
    CHECK(wrap_360_deg(rad_to_deg(e.heading_rad)) == Approx(45.0 * k).margin(1e-6));
  }
}

TEST_CASE("disturbances add exactly what they say, in their frame and window", "[simulate]") {
  SimConfig c = config_for(Scenario::dangling);
  c.trajectory.duration_s = 20;
  const SimLog base = simulate(c, kCalgary, 77);
  Disturbance car;  // walking past a car: 4 s of 20 µT east
  car.t_start_s = 5;
  car.duration_s = 4;
  car.field_uT = Eigen::Vector3d(0, 20, 0);
  Disturbance elevator;  // persistent body-frame change of 10 µT
  elevator.t_start_s = 12;
  elevator.field_uT = Eigen::Vector3d(10, 0, 0);
  elevator.in_body_frame = true;
  elevator.persistent = true;
  c.disturbances = {car, elevator};
  const SimLog dist = simulate(c, kCalgary, 77);
  const Eigen::Matrix3d D = base.sensor.distortion();
  int in_car = 0, in_elev = 0;
  for (std::size_t k = 0; k < base.samples.size(); ++k) {
    const SimSample &a = base.samples[k], &b = dist.samples[k];
    Eigen::Vector3d expect = Eigen::Vector3d::Zero();
    if (a.time_s >= 5 && a.time_s < 9) { expect += rotation_ned_to_body(a.q_true) * car.field_uT; ++in_car; }
    if (a.time_s >= 12) { expect += elevator.field_uT; ++in_elev; }
    CHECK((b.disturbance_body_uT - expect).cwiseAbs().maxCoeff() < 1e-12);
    CHECK((b.mag_raw_uT - a.mag_raw_uT - D * expect).cwiseAbs().maxCoeff() < 1e-11);
    CHECK(b.field_body_uT == a.field_body_uT);  // the earth field itself is untouched
  }
  CHECK(in_car == 200);
  CHECK(in_elev == 400);
}

TEST_CASE("to_samples carries raw, attitude and field", "[simulate]") {
  SimConfig c = config_for(Scenario::dangling);
  c.trajectory.duration_s = 1;
  const SimLog log = simulate(c, kCalgary, 2);
  const auto ref = to_samples(log, true);
  const auto tru = to_samples<float>(log, false);
  REQUIRE(ref.size() == log.samples.size());
  REQUIRE(tru.size() == log.samples.size());
  for (std::size_t k = 0; k < ref.size(); ++k) {
    CHECK(ref[k].mag_raw_uT == log.samples[k].mag_raw_uT);
    CHECK(ref[k].q_nb.coeffs() == log.samples[k].q_ref.coeffs());
    CHECK(ref[k].field_ned_uT == kCalgary);
    CHECK(ref[k].time_s == log.samples[k].time_s);
    CHECK((tru[k].field_body_uT().cast<double>() - log.samples[k].field_body_uT).norm() < 1e-4);
  }
}

TEST_CASE("scenario names round-trip", "[simulate]") {
  for (Scenario s : {Scenario::handheld, Scenario::dangling, Scenario::pocket, Scenario::tumble,
                     Scenario::validation}) {
    Scenario back = Scenario::tumble;
    CHECK(parse_scenario(to_string(s), back));
    CHECK(back == s);
  }
  Scenario x{};
  CHECK_FALSE(parse_scenario("walk", x));
  CHECK_FALSE(parse_scenario("dangle", x));
  CHECK_FALSE(parse_scenario("danglingx", x));
}

TEST_CASE("simulate rejects unusable configurations instead of producing NaN", "[simulate]") {
  SimConfig c = config_for(Scenario::dangling);
  CHECK(simulate(c, kCalgary, 1).status == Status::ok);
  c.trajectory.rate_hz = 0;
  SimLog bad = simulate(c, kCalgary, 1);
  CHECK(bad.status == Status::invalid_input);
  CHECK(bad.samples.empty());
  CHECK(std::string(bad.reason).find("rate_hz") != std::string::npos);
  c = config_for(Scenario::dangling);
  c.trajectory.duration_s = -1;
  CHECK(simulate(c, kCalgary, 1).status == Status::invalid_input);
  c = config_for(Scenario::dangling);
  CHECK(simulate(c, Eigen::Vector3d(16, std::nan(""), 50), 1).status == Status::invalid_input);
  Disturbance d;
  d.field_uT = Eigen::Vector3d(0, HUGE_VAL, 0);
  c.disturbances = {d};
  CHECK(simulate(c, kCalgary, 1).status == Status::invalid_input);
}
