// OnlineCalibrator: calibrates from a simulated walk, flags a persistent change at
// the right time and recalibrates after it, stays quiet on a clean log, flags the
// magnet in the real BROAD trial 30, and does not allocate per sample.
#include "alloc_counter.hpp"
#include "test_support.hpp"

#include <magcal/online_calibrator.hpp>
#include <magcal/simulate.hpp>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace magcal;

namespace {

const Eigen::Vector3d kField(16.0, 1.5, 50.0);  // µT, NED (mid-latitude)

SimLog tumble_log(double duration_s, std::vector<Disturbance> dist, std::uint64_t seed = 7) {
  SimConfig c;
  c.trajectory = default_trajectory(Scenario::tumble);
  c.trajectory.duration_s = duration_s;
  c.trajectory.rate_hz = 25;
  c.disturbances = std::move(dist);
  return simulate(c, kField, seed);
}

struct Seen {
  std::vector<OnlineEventKind> kinds;
  std::vector<double> times;
  int count(OnlineEventKind k) const {
    int n = 0;
    for (OnlineEventKind x : kinds) n += x == k ? 1 : 0;
    return n;
  }
  double first(OnlineEventKind k, double after = -1e9) const {
    for (std::size_t i = 0; i < kinds.size(); ++i)
      if (kinds[i] == k && times[i] >= after) return times[i];
    return -1;
  }
};

template <class S> Seen run(OnlineCalibrator<S>& oc, const SimLog& log) {
  Seen seen;
  for (const Sample<S>& s : to_samples<S>(log)) {
    for (const OnlineEvent<S>& e : oc.update(s)) {
      seen.kinds.push_back(e.kind);
      seen.times.push_back(double(e.time_s));
      INFO(to_string(e.kind) << " t=" << e.time_s << ": " << e.reason());
      CHECK(std::string(e.reason()).size() > 10);
    }
  }
  return seen;
}

}  // namespace

TEMPLATE_TEST_CASE("OnlineCalibrator: names of states and events", "[online]", float, double) {
  CHECK(std::string(to_string(OnlineState::collecting)) == "collecting");
  CHECK(std::string(to_string(OnlineState::recalibrating)) == "recalibrating");
  CHECK(std::string(to_string(OnlineEventKind::environment_changed)) == "environment_changed");
  CHECK(std::string(to_string(OnlineEventKind::recalibrated)) == "recalibrated");
  OnlineCalibrator<TestType> oc;
  CHECK(oc.state() == OnlineState::collecting);
  CHECK_FALSE(oc.has_calibration());
  CHECK_FALSE(oc.heading_trusted());
}

TEMPLATE_TEST_CASE("OnlineCalibrator: clean log calibrates once coverage allows, no disturbance events", "[online]",
                   float, double) {
  const SimLog log = tumble_log(60, {});
  OnlineCalibrator<TestType> oc;
  const Seen seen = run(oc, log);
  REQUIRE(seen.count(OnlineEventKind::calibrated) == 1);
  CHECK(seen.first(OnlineEventKind::calibrated) < 20.0);
  CHECK(seen.count(OnlineEventKind::disturbed) == 0);
  CHECK(seen.count(OnlineEventKind::environment_changed) == 0);
  CHECK(seen.count(OnlineEventKind::recalibrating) == 0);
  CHECK(seen.count(OnlineEventKind::recalibrated) == 0);
  CHECK(oc.state() == OnlineState::monitoring);
  CHECK(oc.heading_trusted());
  // The monitor's limits follow the noise the calibration was accepted with: a
  // 1° reference and 0.3 µT of noise are about the nominal (no widening to speak of).
  const MonitorConfig<TestType>& mc = oc.monitor().config();
  CHECK(mc.heading_noise_sigma_deg > 1.0);
  CHECK(mc.heading_noise_sigma_deg < 3.0);
  CHECK(mc.field_noise_uT > 0.0);
  CHECK(deviation_scale(mc) < 1.2);
  // The expected per-sample heading σ: the calibration's own with the data's noise.
  CHECK(oc.expected_heading_sigma_deg() == mc.heading_noise_sigma_deg);
  CHECK(oc.expected_heading_sigma_deg() > oc.heading_sigma_deg());
  CHECK(OnlineCalibrator<TestType>().expected_heading_sigma_deg() == 0);  // no calibration: unknown
  // The calibration inverts the simulated sensor errors.
  const Calibration<double> truth = log.truth_calibration();
  CHECK((oc.calibration().bias_uT.template cast<double>() - truth.bias_uT).norm() < 1.5);
  CHECK((oc.calibration().soft_iron.template cast<double>() - truth.soft_iron).norm() < 0.05);
  // Selection: far fewer samples accepted than seen, memory bounded by the store.
  CHECK(oc.accepted_samples() <= oc.samples());
  CHECK(oc.stored_samples() <= oc.config().store_capacity);
}

TEMPLATE_TEST_CASE("OnlineCalibrator: a first calibration needs confirm_solves passing solves in a row", "[online]",
                   float, double) {
  const SimLog log = tumble_log(60, {});
  OnlineConfig<TestType> one;
  one.confirm_solves = 1;
  OnlineCalibrator<TestType> first_pass(one);
  const Seen a = run(first_pass, log);
  REQUIRE(a.count(OnlineEventKind::calibrated) == 1);
  const double t1 = a.first(OnlineEventKind::calibrated);
  OnlineCalibrator<TestType> confirmed;  // default: 2
  REQUIRE(confirmed.config().confirm_solves == 2);
  const Seen b = run(confirmed, log);
  REQUIRE(b.count(OnlineEventKind::calibrated) == 1);
  const double t2 = b.first(OnlineEventKind::calibrated);
  // The next solve (solve_interval_s later, with more samples) confirms it; the
  // passing solve before it emits nothing (it was not rejected).
  CHECK(t2 >= t1 + double(confirmed.config().solve_interval_s) - 1e-3);
  for (std::size_t i = 0; i < b.times.size(); ++i) CHECK(std::abs(b.times[i] - t1) > 1e-6);
  CHECK(b.count(OnlineEventKind::rejected) == a.count(OnlineEventKind::rejected));
  // 0 is sanitised to 1.
  OnlineConfig<TestType> zero;
  zero.confirm_solves = 0;
  OnlineCalibrator<TestType> z(zero);
  CHECK(z.config().confirm_solves == 1);
}

TEMPLATE_TEST_CASE("OnlineCalibrator: a persistent device-fixed change is flagged, then recalibrated", "[online]",
                   float, double) {
  Disturbance d;
  d.t_start_s = 40;
  d.persistent = true;
  d.in_body_frame = true;  // a new magnetised part on the device: a new hard iron
  d.field_uT = Eigen::Vector3d(8, -6, 5);
  const SimLog log = tumble_log(90, {d});
  OnlineCalibrator<TestType> oc;
  const Seen seen = run(oc, log);
  REQUIRE(seen.count(OnlineEventKind::calibrated) == 1);
  CHECK(seen.first(OnlineEventKind::calibrated) < 40.0);
  // Nothing before the change.
  const double disturbed = seen.first(OnlineEventKind::disturbed);
  CHECK((disturbed < 0 || disturbed >= 40.0));
  const double changed = seen.first(OnlineEventKind::environment_changed);
  REQUIRE(changed >= 40.0);
  CHECK(changed <= 42.0);  // the monitor confirms a steady 10 µT step in ≈1.3 s
  const double recal = seen.first(OnlineEventKind::recalibrating);
  REQUIRE(recal >= 43.0);
  CHECK(recal <= 44.5);  // min_recal_duration_s = 3 s (+ two blocks)
  const double again = seen.first(OnlineEventKind::recalibrated);
  REQUIRE(again > recal);
  CHECK(again < 70.0);
  CHECK(oc.state() == OnlineState::monitoring);
  // The new calibration holds the new hard iron: raw = D(h + d) + b → bias' = b + D d.
  const Eigen::Vector3d new_bias = log.sensor.hard_iron_uT + log.sensor.distortion() * d.field_uT;
  CHECK((oc.calibration().bias_uT.template cast<double>() - new_bias).norm() < 2.0);
}

TEMPLATE_TEST_CASE("OnlineCalibrator: a world-fixed change cannot be calibrated away and is rejected", "[online]",
                   float, double) {
  Disturbance d;
  d.t_start_s = 40;
  d.persistent = true;
  d.field_uT = Eigen::Vector3d(0, 9, 6);  // NED: a structure, not the earth field
  const SimLog log = tumble_log(70, {d});
  OnlineCalibrator<TestType> oc;
  const Seen seen = run(oc, log);
  REQUIRE(seen.count(OnlineEventKind::calibrated) == 1);
  CHECK(seen.first(OnlineEventKind::environment_changed) >= 40.0);
  CHECK(seen.first(OnlineEventKind::recalibrating) >= 40.0);
  CHECK(seen.count(OnlineEventKind::recalibrated) == 0);
  CHECK(seen.count(OnlineEventKind::rejected) >= 1);
  CHECK(oc.state() == OnlineState::recalibrating);
  CHECK_FALSE(oc.heading_trusted());
}

TEMPLATE_TEST_CASE("OnlineCalibrator: a short transient is disturbed only, then cleared", "[online]", float, double) {
  Disturbance d;
  d.t_start_s = 40;
  d.duration_s = 1.0;
  d.field_uT = Eigen::Vector3d(15, -10, 5);
  const SimLog log = tumble_log(50, {d});
  OnlineCalibrator<TestType> oc;
  const Seen seen = run(oc, log);
  REQUIRE(seen.count(OnlineEventKind::calibrated) == 1);
  const double dist = seen.first(OnlineEventKind::disturbed);
  REQUIRE(dist >= 40.0);
  CHECK(dist <= 40.6);
  CHECK(seen.first(OnlineEventKind::cleared, dist) > dist);
  CHECK(seen.count(OnlineEventKind::recalibrating) == 0);
  CHECK(oc.state() == OnlineState::monitoring);
}

TEMPLATE_TEST_CASE("OnlineCalibrator: starts monitoring from an initial calibration", "[online]", float, double) {
  const SimLog log = tumble_log(20, {});
  OnlineConfig<TestType> cfg;
  cfg.refine = false;
  OnlineCalibrator<TestType> oc(cfg, log.truth_calibration().cast<TestType>());
  CHECK(oc.state() == OnlineState::monitoring);
  CHECK(oc.heading_trusted());
  const Seen seen = run(oc, log);
  CHECK(seen.kinds.empty());
  CHECK(oc.solve_attempts() == 0);
}

TEMPLATE_TEST_CASE("OnlineCalibrator: no heap allocation per sample", "[online][alloc]", float, double) {
  const SimLog log = tumble_log(60, {});
  const std::vector<Sample<TestType>> samples = to_samples<TestType>(log);
  SECTION("monitoring (initial calibration, no refinement, no time-offset estimate): never") {
    OnlineConfig<TestType> cfg;
    cfg.refine = false;
    cfg.estimate_time_offset = false;
    OnlineCalibrator<TestType> oc(cfg, log.truth_calibration().cast<TestType>());
    const long before = test::allocation_count();
    long events = 0;
    for (const Sample<TestType>& s : samples) events += oc.update(s).count;
    CHECK(test::allocation_count() == before);
    CHECK(events == 0);
    CHECK(oc.time_offset_attempts() == 0);
  }
  SECTION("monitoring with the time-offset estimate: only its solves allocate, a few of them") {
    OnlineConfig<TestType> cfg;
    cfg.refine = false;
    OnlineCalibrator<TestType> oc(cfg, log.truth_calibration().cast<TestType>());
    long allocating_updates = 0;
    for (const Sample<TestType>& s : samples) {
      const long attempts = oc.time_offset_attempts();
      const long before = test::allocation_count();
      for (const OnlineEvent<TestType>& e : oc.update(s)) CHECK(e.kind == OnlineEventKind::time_offset);
      if (test::allocation_count() != before) {
        ++allocating_updates;
        CHECK(oc.time_offset_attempts() == attempts + 1);
      }
    }
    CHECK(oc.time_offset_attempts() >= 1);
    CHECK(oc.time_offset_attempts() <= 15);  // at most one per block_s (4 s) of 60 s
    CHECK(allocating_updates <= oc.time_offset_attempts());
  }
  SECTION("collecting: only the updates that solved allocate") {
    OnlineCalibrator<TestType> oc;
    long allocating_updates = 0, solving_updates = 0;
    for (const Sample<TestType>& s : samples) {
      const long solves = oc.solve_attempts() + oc.time_offset_attempts();
      const long before = test::allocation_count();
      (void)oc.update(s);
      const bool allocated = test::allocation_count() != before;
      const bool solved = oc.solve_attempts() + oc.time_offset_attempts() != solves;
      allocating_updates += allocated ? 1 : 0;
      solving_updates += solved ? 1 : 0;
      if (allocated) CHECK(solved);
    }
    CHECK(solving_updates >= 1);
    CHECK(solving_updates < 40);  // every solve_interval_s at most: 60 s / 2 s
    CHECK(allocating_updates <= solving_updates);
  }
  SECTION("steady-state monitoring with refinement: attitudes revisited, bins full, no solve, no allocation") {
    OnlineConfig<TestType> cfg;
    cfg.max_samples_per_bin = 2;
    OnlineCalibrator<TestType> oc(cfg);
    for (const Sample<TestType>& s : samples) (void)oc.update(s);
    REQUIRE(oc.has_calibration());
    // The same attitudes again fill every visited bin to its cap of 2 ...
    for (Sample<TestType> s : samples) {
      s.time_s += TestType(60);
      (void)oc.update(s);
    }
    REQUIRE(oc.state() == OnlineState::monitoring);
    // ... so a third pass accepts nothing, solves nothing and allocates nothing.
    const long solves = oc.solve_attempts(), accepted = oc.accepted_samples();
    const long before = test::allocation_count();
    for (Sample<TestType> s : samples) {
      s.time_s += TestType(120);
      (void)oc.update(s);
    }
    const long allocations = test::allocation_count() - before;
    CHECK(oc.accepted_samples() == accepted);
    CHECK(oc.solve_attempts() == solves);
    CHECK(allocations == 0);
    CHECK(oc.state() == OnlineState::monitoring);
  }
}

TEMPLATE_TEST_CASE("OnlineCalibrator: invalid samples are ignored", "[online]", float, double) {
  OnlineCalibrator<TestType> oc;
  Sample<TestType> s;
  s.mag_raw_uT << TestType(NAN), 0, 0;
  s.field_ned_uT << 16, 1, 50;
  (void)oc.update(s);
  s.mag_raw_uT << 1, 2, 3;
  s.field_ned_uT.setZero();
  (void)oc.update(s);
  CHECK(oc.rejected_samples() == 2);
  CHECK(oc.samples() == 0);
  // One orientation held still: only max_samples_per_bin of it enter the fit.
  s.field_ned_uT << 16, 1, 50;
  for (int i = 0; i < 500; ++i) {
    s.time_s = TestType(i) / TestType(50);
    (void)oc.update(s);
  }
  CHECK(oc.samples() == 500);
  CHECK(oc.accepted_samples() == oc.config().max_samples_per_bin);
}

namespace {
// Minimal reader for the BROAD CSV (columns documented in PROVENANCE.md).
template <class S> std::vector<Sample<S>> read_broad(const std::string& path, const Vector3<S>& field_ned_uT) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) names.push_back(c);
  }
  auto col = [&](const char* n) {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == n) return i;
    return names.size();
  };
  const std::size_t it = col("time_s"), mx = col("mag_x"), my = col("mag_y"), mz = col("mag_z"), qw = col("qw"),
                    qx = col("qx"), qy = col("qy"), qz = col("qz");
  std::vector<Sample<S>> out;
  std::vector<double> v(names.size());
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string c;
    for (std::size_t i = 0; i < names.size() && std::getline(ss, c, ','); ++i) v[i] = std::stod(c);
    Sample<S> s;
    s.time_s = S(v[it]);
    s.mag_raw_uT = Vector3<S>(S(v[mx]), S(v[my]), S(v[mz]));
    s.q_nb = Quaternion<S>(S(v[qw]), S(v[qx]), S(v[qy]), S(v[qz]));
    s.field_ned_uT = field_ned_uT;
    s.has_reference_heading = true;
    out.push_back(s);
  }
  return out;
}
}  // namespace

TEMPLATE_TEST_CASE("OnlineCalibrator: BROAD trial 30 (magnet) is flagged, calibrated on trial 02", "[online][real]",
                   float, double) {
  MAGCAL_REQUIRE_SHARED();
  const auto dir = test::shared_dir() / "data" / "real" / "broad";
  // IGRF at TU Berlin, 2021.0 (PROVENANCE.md): D = +4.36°, I = 67.96°, |F| = 49.82 µT.
  const double deg = 3.14159265358979323846 / 180;
  const double D = 4.36 * deg, I = 67.96 * deg, F = 49.82;
  const Vector3<TestType> field(TestType(F * std::cos(I) * std::cos(D)), TestType(F * std::cos(I) * std::sin(D)),
                                TestType(F * std::sin(I)));
  // The initial calibration comes from the undisturbed trial 02, fitted offline
  // (its local-field estimate holds the lab field being ≈11 % weaker than IGRF); the
  // online calibrator then monitors trial 30 (magnet) and, for comparison, the
  // undisturbed trial 05 from it.
  FitOptions<TestType> fo;
  fo.kind = FitKind::diagonal;
  const FitResult<TestType> fit = fit_calibration(
      read_broad<TestType>((dir / "broad_02_undisturbed_slow_rotation_B.csv").string(), field), fo);
  INFO("trial 02 fit: " << fit.reason);
  REQUIRE(fit.ok());
  OnlineConfig<TestType> cfg;
  cfg.refine = false;
  struct Counts { int disturbed = 0, changed = 0; long untrusted = 0, n = 0; };
  const auto run = [&](const char* file, const OnlineConfig<TestType>& c_cfg) {
    // With the local field the fit was made against (the lab's field is weaker than IGRF).
    OnlineCalibrator<TestType> oc(c_cfg, fit.calibration, fit.predicted_heading_sigma_deg,
                                  fit.local_field_offset_ned_uT);
    Counts c;
    for (const Sample<TestType>& s : read_broad<TestType>((dir / file).string(), field)) {
      for (const OnlineEvent<TestType>& e : oc.update(s)) {
        c.disturbed += e.kind == OnlineEventKind::disturbed;
        c.changed += e.kind == OnlineEventKind::environment_changed;
      }
      ++c.n;
      c.untrusted += oc.heading_trusted() ? 0 : 1;
    }
    return c;
  };
  const Counts clean = run("broad_05_undisturbed_slow_rotation_with_breaks_B.csv", cfg);
  const Counts magnet = run("broad_30_disturbed_stationary_magnet_C.csv", cfg);
  INFO("untrusted samples: trial 05 " << clean.untrusted << "/" << clean.n << ", trial 30 "
                                      << magnet.untrusted << "/" << magnet.n);
  const long n = magnet.n, untrusted = magnet.untrusted;
  const int disturbed = magnet.disturbed, changed = magnet.changed;
  // The magnet makes a much larger share of trial 30 untrusted than the clean trial.
  CHECK(double(magnet.untrusted) / double(magnet.n) > 2.0 * double(clean.untrusted) / double(clean.n));
  CHECK(disturbed + changed >= 1);
  // The magnet is near the path for part of the trial, not all of it.
  CHECK(untrusted > n / 50);
  CHECK(untrusted < n);

  // The lab reference heading is ≈3° RMS (PROVENANCE.md): stating it widens the
  // monitor's heading limits (6°/4° → 18°/12°). The clean trial then raises fewer
  // spurious heading alarms, and the magnet is still flagged. Measured (float and
  // double alike): trial 05 disturbed events 8 → 2, untrusted samples 4.8 % → 1.6 %;
  // trial 30 disturbed events 8 → 8, untrusted 49.2 % → 48.6 %.
  OnlineConfig<TestType> cfg3 = cfg;
  cfg3.monitor.reference_heading_sigma_deg = 3;
  cfg3.limits.reference_heading_sigma_deg = 3;
  const Counts clean3 = run("broad_05_undisturbed_slow_rotation_with_breaks_B.csv", cfg3);
  const Counts magnet3 = run("broad_30_disturbed_stationary_magnet_C.csv", cfg3);
  INFO("trial 05 disturbed events: sigma 1 deg " << clean.disturbed << ", sigma 3 deg " << clean3.disturbed
                                                  << "; untrusted " << clean.untrusted << " -> " << clean3.untrusted);
  INFO("trial 30 disturbed events: sigma 1 deg " << magnet.disturbed << ", sigma 3 deg " << magnet3.disturbed
                                                  << "; untrusted " << magnet.untrusted << " -> " << magnet3.untrusted);
  CHECK(2 * clean3.disturbed <= clean.disturbed);
  CHECK(2 * clean3.untrusted < clean.untrusted);
  CHECK(magnet3.disturbed + magnet3.changed >= 1);
  CHECK(double(magnet3.untrusted) / double(magnet3.n) > 2.0 * double(clean3.untrusted) / double(clean3.n));
}

// Trial 02 online (issue #4): under the default limits every candidate is
// rejected by heading_p95 (5.9–7.1° > 5°), and so is the offline fit of the whole
// trial: the per-sample heading error against the lab's optical reference is
// ≈3° RMS even with a good calibration (PROVENANCE.md: 3.1° RMS before and after
// a per-axis fit), while the default heading limits assume a 1° reference.
// Stating that accuracy (QualityLimits::reference_heading_sigma_deg = 3) widens
// the two heading limits by the excess reference error; the first candidate
// (t = 102 s) is then accepted. Its heading on trial 05 is close to the offline
// fit's, not equal: measured mean |error| on trial 05 (|pitch| < 60°) online
// 2.69° (affine, refined until 148 s, 5605 selected samples), offline fit of all
// of trial 02 2.36°, device calibration 2.39°. The gap is the online sample
// selection (at most 20 samples per 15° attitude bin weights rarely visited
// attitudes like common ones; with the cap lifted it is 2.46°), and it is
// causal (offline fit of the first 148 s: 2.40°). Hence the 0.4° tolerance.
TEST_CASE("OnlineCalibrator: BROAD trial 02 is accepted with the stated 3 deg reference heading accuracy",
          "[online][real]") {
  MAGCAL_REQUIRE_SHARED();
  const auto dir = test::shared_dir() / "data" / "real" / "broad";
  const double deg = 3.14159265358979323846 / 180;
  const double D = 4.36 * deg, I = 67.96 * deg, F = 49.82;
  const Vector3<double> field(F * std::cos(I) * std::cos(D), F * std::cos(I) * std::sin(D), F * std::sin(I));
  const std::vector<Sample<double>> t02 =
      read_broad<double>((dir / "broad_02_undisturbed_slow_rotation_B.csv").string(), field);
  const std::vector<Sample<double>> t05 =
      read_broad<double>((dir / "broad_05_undisturbed_slow_rotation_with_breaks_B.csv").string(), field);
  REQUIRE(t02.size() > 40000);
  REQUIRE(t05.size() > 40000);
  // Mean |heading error| (deg) on trial 05 over |pitch| < 60° (as test_real_broad.cpp).
  const auto heading_mean = [&](const Calibration<double>& cal) {
    double sum = 0;
    long n = 0;
    for (const Sample<double>& s : t05) {
      if (std::abs(rad_to_deg(euler_from_quaternion(s.q_nb).pitch_rad)) >= 60.0) continue;
      sum += std::abs(rad_to_deg(heading_error(cal.apply(s.mag_raw_uT), s.q_nb, declination_of(field))));
      ++n;
    }
    return sum / double(n);
  };

  SECTION("default limits: the error budget (reference 1 deg + the measured field noise) accepts trial 02") {
    // Before the budget, the fixed 5° p95 limit refused every candidate here.
    OnlineCalibrator<double> oc;
    for (const Sample<double>& s : t02) oc.update(s);
    REQUIRE(oc.has_calibration());
    const FitResult<double> offline = fit_calibration(t02, FitOptions<double>());
    REQUIRE(offline.ok());
    INFO("trial 05: online " << heading_mean(oc.calibration()) << " deg, offline " << heading_mean(offline.calibration));
    CHECK(std::abs(heading_mean(oc.calibration()) - heading_mean(offline.calibration)) <= 0.4);
  }
  SECTION("reference heading sigma 3 deg: accepted, trial 05 heading as the offline fit's") {
    OnlineConfig<double> cfg;
    cfg.limits.reference_heading_sigma_deg = 3;
    OnlineCalibrator<double> oc(cfg);
    int calibrated = 0;
    double t_cal = -1;
    std::string why;
    for (const Sample<double>& s : t02)
      for (const OnlineEvent<double>& e : oc.update(s))
        if (e.kind == OnlineEventKind::calibrated) {
          ++calibrated;
          t_cal = double(e.time_s);
          why = e.reason();
        }
    INFO("calibrated at t=" << t_cal << " s: " << why);
    REQUIRE(oc.has_calibration());
    CHECK(calibrated == 1);
    CHECK(why.find("calibration accepted") != std::string::npos);
    const FitResult<double> offline = fit_calibration(t02, FitOptions<double>());
    REQUIRE(offline.ok());
    const double online_deg = heading_mean(oc.calibration()), offline_deg = heading_mean(offline.calibration);
    INFO("trial 05 mean |heading error|: online " << online_deg << " deg (" << to_string(oc.calibration().fit)
                                                  << "), offline " << offline_deg << " deg ("
                                                  << to_string(offline.kind) << ")");
    CHECK(std::abs(online_deg - offline_deg) <= 0.4);
  }
}

TEST_CASE("OnlineCalibrator: a reason cut at its capacity ends on a whole UTF-8 character", "[online]") {
  const auto cut = [](std::string s) {
    s.push_back('\0');
    magcal::detail::drop_partial_utf8_tail(s.data());
    return std::string(s.c_str());
  };
  CHECK(cut("span 5\xC2") == "span 5");            // "°" cut after its first byte
  CHECK(cut("span 5\xC2\xB0") == "span 5\xC2\xB0");  // whole "°" kept
  CHECK(cut("a \xE2\x89") == "a ");                 // "≤" (3 bytes) cut after two
  CHECK(cut("a \xE2\x89\xA4") == "a \xE2\x89\xA4");
  CHECK(cut("plain") == "plain");
  CHECK(cut("") == "");
}
