// Tests of time_offset.hpp: the estimate of the magnetometer-to-reference time
// offset (synthetic walks with a known shift; the Inria phone recordings against
// their trials.json checks.mag_latency_check) and the re-pairing (AttitudeShifter).
#include "magcal/calibration_accumulator.hpp"
#include "magcal/online_calibrator.hpp"
#include "magcal/simulate.hpp"
#include "magcal/time_offset.hpp"
#include "inria_recordings.hpp"

#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace magcal;

namespace {

/// A dangling walk (arm swing ± 10° at 0.9 Hz, a 70° turn; about 1 rad/s) whose
/// magnetometer reads the field of the attitude at t + offset_s, with the
/// reference attitude at t (mocap-like: 0.05° white noise).
template <class Scalar> std::vector<Sample<Scalar>> shifted_walk(double offset_s, std::uint64_t seed) {
  SimConfig c;
  c.trajectory = default_trajectory(Scenario::dangling);
  c.trajectory.duration_s = 60;
  c.reference.heading_noise_deg = 0.05;
  c.reference.attitude_noise_deg = 0.05;
  const Eigen::Vector3d f(16.3 * std::cos(0.2), 16.3 * std::sin(0.2), 52.6);  // Calgary-like, µT
  const SimLog log = simulate(c, f, seed);
  REQUIRE(log.status == Status::ok);
  const Eigen::Matrix3d D = log.sensor.distortion();
  std::vector<Sample<Scalar>> out = to_samples<Scalar>(log);
  for (std::size_t k = 0; k < out.size(); ++k) {
    const SimSample& s = log.samples[k];
    const Eigen::Quaterniond q = true_attitude(c.trajectory, s.time_s + offset_s).normalized();
    const Eigen::Vector3d noise = s.mag_raw_uT - D * s.field_body_uT - log.sensor.hard_iron_uT;
    out[k].mag_raw_uT = (D * (q.conjugate() * f) + log.sensor.hard_iron_uT + noise).template cast<Scalar>();
  }
  return out;
}

template <class Scalar> TimeOffsetEstimate<Scalar> estimate(const std::vector<Sample<Scalar>>& v) {
  return estimate_time_offset<Scalar>([&v](auto&& visit) {
    for (const Sample<Scalar>& s : v) visit(s);
  });
}

/// The time_offset events of feeding v to oc: how many, and the last one's
/// offset and σ; each event's reason must contain `words`.
template <class Scalar> struct ReportedOffset {
  int events{0};
  Scalar offset_s{0}, stddev_s{0};
};
template <class Scalar>
ReportedOffset<Scalar> feed_and_collect(OnlineCalibrator<Scalar>& oc, const std::vector<Sample<Scalar>>& v,
                                        const std::string& words) {
  ReportedOffset<Scalar> r;
  for (const Sample<Scalar>& s : v)
    for (const OnlineEvent<Scalar>& e : oc.update(s)) {
      if (e.kind != OnlineEventKind::time_offset) continue;
      INFO(e.reason());
      CHECK(e.has_time_offset);
      CHECK(std::string(e.reason()).find(words) != std::string::npos);
      ++r.events;
      r.offset_s = e.time_offset_s;
      r.stddev_s = e.time_offset_stddev_s;
    }
  return r;
}

}  // namespace

TEMPLATE_TEST_CASE("time offset: a known shift of a simulated walk is recovered within its stated sigma",
                   "[time_offset]", float, double) {
  // Float: the sums of 3000 normalised samples keep ~1e-5 relative precision,
  // far below the noise of δ (≈ 1 ms); the same 3σ bound applies.
  for (const double truth : {-0.030, 0.0, 0.012}) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      const TimeOffsetEstimate<TestType> e = estimate(shifted_walk<TestType>(truth, seed));
      INFO("truth " << truth << " s, seed " << seed << ": " << e.offset_s << " ± " << e.stddev_s << " s; "
                    << e.reason);
      REQUIRE(e.ok());
      CHECK(e.determined);
      CHECK(e.blocks >= 8);
      // 3σ: a 99.7 % bound per case; 18 cases.
      CHECK(std::abs(double(e.offset_s) - truth) <= 3 * double(e.stddev_s));
      // The sensor noise (0.3 µT) over the field rate of the walk gives σ of a
      // fraction of a millisecond; 3 ms would mean the estimate lost its signal.
      CHECK(e.stddev_s < TestType(0.003));
      CHECK(e.stddev_s >= e.white_stddev_s * TestType(0.5));
    }
  }
}

TEMPLATE_TEST_CASE("time offset: the online calibrator reports the lag of the walk it monitors, once",
                   "[time_offset][online]", float, double) {
  for (const double truth : {-0.030, 0.0}) {
    const std::vector<Sample<TestType>> v = shifted_walk<TestType>(truth, 4);
    // Monitoring from a calibration unaffected by the lag (the joint fit's own).
    const TimeOffsetEstimate<TestType> batch = estimate(v);
    REQUIRE(batch.ok());
    OnlineConfig<TestType> cfg;
    cfg.refine = false;
    cfg.fit.prior.reference_heading_sigma_deg = TestType(0.05);
    OnlineCalibrator<TestType> oc(cfg, batch.calibration);
    const ReportedOffset<TestType> r = feed_and_collect(oc, v, truth < 0 ? "lags" : "");
    const int events = r.events;
    const TestType reported = r.offset_s, sigma = r.stddev_s;
    const TimeOffsetEstimate<TestType> final_estimate = oc.time_offset();
    INFO("truth " << truth << " s: event " << reported << " ± " << sigma << " s, at the end " << final_estimate.offset_s
                  << " ± " << final_estimate.stddev_s << " s");
    CHECK(events == 1);
    REQUIRE(final_estimate.determined);
    // First order (no re-pairing): the linearisation loses (2πfδ)²/6 of δ, under
    // 1 % for the walk's 0.9 Hz swing; 3σ per case.
    CHECK(std::abs(double(reported) - truth) <= 3 * double(sigma) + 0.01 * std::abs(truth));
    CHECK(std::abs(double(final_estimate.offset_s) - truth) <= 3 * double(final_estimate.stddev_s) + 0.01 * std::abs(truth));
  }
  OnlineConfig<TestType> off;
  off.estimate_time_offset = false;
  OnlineCalibrator<TestType> oc(off, Calibration<TestType>::identity());
  for (const Sample<TestType>& s : shifted_walk<TestType>(-0.03, 5))
    for (const OnlineEvent<TestType>& e : oc.update(s)) CHECK(e.kind != OnlineEventKind::time_offset);
  CHECK_FALSE(oc.time_offset().ok());
  CHECK(oc.time_offset_attempts() == 0);
}

TEMPLATE_TEST_CASE("time offset: the online calibrator reports a lag before its first calibration",
                   "[time_offset][online]", float, double) {
  const double truth = -0.030;
  const std::vector<Sample<TestType>> v = shifted_walk<TestType>(truth, 6);
  OnlineConfig<TestType> cfg;
  cfg.min_accepted_samples = 1000000;  // never solves a candidate: it stays collecting
  OnlineCalibrator<TestType> oc(cfg);
  const ReportedOffset<TestType> r = feed_and_collect(oc, v, "before a calibration");
  const TestType reported = r.offset_s, sigma = r.stddev_s;
  INFO("event " << reported << " ± " << sigma << " s");
  REQUIRE(oc.state() == OnlineState::collecting);
  CHECK(r.events == 1);
  // The joint fit's calibration from its first block, the rest as for the
  // estimate while monitoring: 3σ plus the first-order loss.
  CHECK(sigma > 0);
  CHECK(std::abs(double(reported) - truth) <= 3 * double(sigma) + 0.01 * std::abs(truth));
  // The caller re-pairs: the samples collected the old way go, the estimate starts over.
  REQUIRE(oc.accepted_samples() > 0);
  oc.restart_time_offset();
  CHECK(oc.accepted_samples() == 0);
  CHECK_FALSE(oc.time_offset().ok());  // nothing fed since
}

TEST_CASE("time offset: the joint fit returns the affine calibration and the residual drop", "[time_offset]") {
  const std::vector<Sample<double>> v = shifted_walk<double>(-0.03, 7);
  const TimeOffsetEstimate<double> e = estimate(v);
  REQUIRE(e.ok());
  CHECK(e.residual_rms_uT < e.residual_rms_no_offset_uT);
  CHECK(e.residual_rms_uT < 0.45);  // the sensor's 0.3 µT noise plus the reference's 0.05°·F
  CHECK(e.calibration.fit == FitKind::affine);
  CHECK(e.field_rate_rms_uT_s > 5);
  CHECK(e.skipped == 6);  // the 3 first and last samples (50 Hz) have no neighbour half_span_s (0.05 s) away
}

TEST_CASE("time offset: no rotation is rank deficient, too short is not determined", "[time_offset]") {
  std::vector<Sample<double>> still(500);
  for (std::size_t k = 0; k < still.size(); ++k) {
    still[k].time_s = 0.02 * double(k);
    still[k].field_ned_uT = Vector3<double>(20, 1, 40);
    still[k].mag_raw_uT = Vector3<double>(100, -50, 300) + Vector3<double>(0.01 * std::sin(double(k)), 0, 0);
  }
  const TimeOffsetEstimate<double> e = estimate(still);
  CHECK_FALSE(e.ok());
  CHECK_FALSE(e.determined);
  CHECK(e.status == Status::rank_deficient);
  // 20 s: 5 blocks of 4 s < 8.
  std::vector<Sample<double>> v = shifted_walk<double>(-0.03, 4);
  v.resize(1000);
  const TimeOffsetEstimate<double> s = estimate(v);
  REQUIRE(s.ok());
  CHECK_FALSE(s.determined);
  CHECK(s.stddev_s == 0);
  CHECK(s.reason.find("blocks") != std::string::npos);
}

TEST_CASE("time offset: gaps break the central differences", "[time_offset]") {
  std::vector<Sample<double>> v = shifted_walk<double>(-0.02, 5);
  for (std::size_t k = 1000; k < v.size(); ++k) v[k].time_s += 1.0;  // a 1 s hole after row 999
  TimeOffsetAccumulator<double> acc;
  for (const auto& s : v) acc.add(s);
  const TimeOffsetEstimate<double> e = acc.solve();
  REQUIRE(e.ok());
  // Both ends of the log and both sides of the hole: the 3 samples at each end
  // (±0.06 s at 50 Hz) that have no neighbour half_span_s (0.05 s) away.
  CHECK(e.skipped == 12);
  CHECK(std::abs(e.offset_s + 0.02) < 0.003);
}

TEST_CASE("AttitudeShifter: pairs each row with the attitude at t + offset, drops rows at the ends and in gaps",
          "[time_offset]") {
  const TrajectoryConfig tc = default_trajectory(Scenario::dangling);
  const double rate = 50;
  for (const double offset : {-0.03, 0.03, 0.0}) {
    AttitudeShifter<double, int> shift(offset);
    std::vector<std::pair<int, Eigen::Quaterniond>> got;
    auto drain = [&] {
      int item = 0;
      Eigen::Quaterniond q;
      bool heading = false;
      while (shift.pop(item, q, heading)) {
        CHECK(heading);
        got.emplace_back(item, q);
      }
    };
    const int n = 500;
    for (int k = 0; k < n; ++k) {
      double t = k / rate;
      if (k >= 300) t += 0.5;  // a 0.52 s gap between rows 299 and 300
      shift.push(k, t, true_attitude(tc, t), true);
      drain();
    }
    shift.finish();
    drain();
    // 0.03 s at 50 Hz: t + δ leaves the rows for 2 rows at one end (δ ≠ 0), and
    // the gap swallows 2 rows on one side of it.
    const long ends = offset == 0.0 ? 0 : 2, gaps = offset == 0.0 ? 0 : 2;
    CHECK(shift.dropped_at_ends() == ends);
    CHECK(shift.dropped_in_gaps() == gaps);
    CHECK(shift.emitted() == n - ends - gaps);
    REQUIRE(long(got.size()) == shift.emitted());
    double worst_deg = 0;
    for (const auto& [k, q] : got) {
      const double t = k / rate + (k >= 300 ? 0.5 : 0.0);
      const Eigen::Quaterniond want = true_attitude(tc, t + offset);
      worst_deg = std::max(worst_deg, rad_to_deg(want.angularDistance(q)));
    }
    // slerp between 20 ms neighbours of a ~1 rad/s motion: the chord error is
    // ≈ α·(Δt)²/8 for an angular acceleration α ≈ 6 rad/s² → 0.02°.
    CHECK(worst_deg < 0.05);
  }
}

TEST_CASE("time offset: re-pairing with the estimate leaves no offset", "[time_offset]") {
  const std::vector<Sample<double>> v = shifted_walk<double>(-0.027, 9);
  const TimeOffsetEstimate<double> e = estimate(v);
  REQUIRE(e.determined);
  AttitudeShifter<double> shift(e.offset_s);
  std::vector<Sample<double>> w;
  Sample<double> s;
  Eigen::Quaterniond q;
  bool heading = true;
  for (const auto& x : v) {
    shift.push(x, x.time_s, x.q_nb, x.has_reference_heading);
    while (shift.pop(s, q, heading)) { s.q_nb = q; w.push_back(s); }
  }
  const TimeOffsetEstimate<double> r = estimate(w);
  REQUIRE(r.ok());
  CHECK(std::abs(r.offset_s) <= 3 * r.stddev_s);
  CHECK(std::abs(r.offset_s) < 0.001);
}

// ---------------------------------------------------------------------------
// Real recordings (../shared/data/real/inria-phones)
// ---------------------------------------------------------------------------

namespace {

using test::read_inria;
const std::string inria_dir = std::string(MAGCAL_SHARED_DIR) + "/data/real/inria-phones/";

std::vector<Sample<double>> repaired(const std::vector<Sample<double>>& v, double offset_s) {
  AttitudeShifter<double> shift(offset_s);
  std::vector<Sample<double>> w;
  Sample<double> s;
  Eigen::Quaterniond q;
  bool heading = true;
  auto drain = [&] {
    while (shift.pop(s, q, heading)) { s.q_nb = q; w.push_back(s); }
  };
  for (const auto& x : v) { shift.push(x, x.time_s, x.q_nb, true); drain(); }
  shift.finish();
  drain();
  return w;
}

Calibration<double> affine_fit(const std::vector<Sample<double>>& v) {
  FitOptions<double> fo;
  fo.kind = FitKind::affine;
  fo.enforce_coverage = false;
  CalibrationAccumulator<double> acc(models_needed(fo));
  for (const auto& s : v) acc.add(s);
  const FitResult<double> r = acc.solve(fo);
  REQUIRE(r.status != Status::rank_deficient);
  return r.calibration;
}

}  // namespace

TEST_CASE("time offset: the Inria phone recordings agree with trials.json mag_latency_check",
          "[time_offset][real]") {
  std::ifstream tj(inria_dir + "trials.json");
  if (!tj) {
    WARN("skipped: " << inria_dir << "trials.json not found (the shared data is not next to the source tree)");
    return;
  }
  const nlohmann::json trials = nlohmann::json::parse(tj)["trials"];
  int checked = 0;
  std::printf("%-38s %9s %8s %9s %7s\n", "trial", "est ms", "sigma ms", "json ms", "diff ms");
  for (const auto& t : trials) {
    if (!t["checks"].contains("mag_latency_check")) continue;  // given for the undisturbed trials only
    const double truth = t["checks"]["mag_latency_check"]["best_extra_shift_s"].get<double>();
    const auto& f = t["model_field"]["NED_uT"];
    const Vector3<double> field(f[0].get<double>(), f[1].get<double>(), f[2].get<double>());
    const std::vector<Sample<double>> v = read_inria(t["file"].get<std::string>(), field);
    const TimeOffsetEstimate<double> e = estimate(v);
    std::printf("%-38s %9.1f %8.1f %9.1f %7.1f\n", t["file"].get<std::string>().c_str(), e.offset_s * 1e3,
                e.stddev_s * 1e3, truth * 1e3, (e.offset_s - truth) * 1e3);
    INFO(t["file"].get<std::string>() << ": " << e.offset_s << " ± " << e.stddev_s << " s vs " << truth << " s; "
                                      << e.reason);
    REQUIRE(e.ok());
    CHECK(e.determined);
    // Tolerance: 2σ of the estimate plus 1.5 ms for the reference value itself
    // (a grid search over an affine-fit residual, rows and field handled in its
    // own way; the two methods differ by up to ~1 ms where the motion is fast).
    CHECK(std::abs(e.offset_s - truth) <= 2 * e.stddev_s + 0.0015);
    ++checked;
  }
  CHECK(checked == 24);
}

TEST_CASE("time offset: correcting the Nexus 5 lag lowers the heading error of a fast recording",
          "[time_offset][real]") {
  std::ifstream tj(inria_dir + "trials.json");
  if (!tj) {
    WARN("skipped: " << inria_dir << "trials.json not found (the shared data is not next to the source tree)");
    return;
  }
  const nlohmann::json trials = nlohmann::json::parse(tj)["trials"];
  auto load = [&](const std::string& name) {
    for (const auto& t : trials)
      if (t["file"].get<std::string>() == name + ".csv") {
        const auto& f = t["model_field"]["NED_uT"];
        return read_inria(name + ".csv", Vector3<double>(f[0].get<double>(), f[1].get<double>(), f[2].get<double>()));
      }
    FAIL("no trial " << name);
    return std::vector<Sample<double>>();
  };
  // Calibrate on the fast RunningHand recording; evaluate on it and on the other
  // recording of the same phone and day (RunningPocket), each paired as given and
  // re-paired with its own estimated offset.
  const std::vector<Sample<double>> cal_raw = load("Thibaud_Nexus5_NoDist_RunningHand");
  const std::vector<Sample<double>> eval_raw = load("Thibaud_Nexus5_NoDist_RunningPocket");
  const TimeOffsetEstimate<double> ec = estimate(cal_raw), ee = estimate(eval_raw);
  REQUIRE(ec.determined);
  REQUIRE(ee.determined);
  const std::vector<Sample<double>> cal_fix = repaired(cal_raw, ec.offset_s), eval_fix = repaired(eval_raw, ee.offset_s);
  const Calibration<double> c_raw = affine_fit(cal_raw), c_fix = affine_fit(cal_fix);
  const double same_raw = test::mean_heading_error_deg(cal_raw, c_raw), same_fix = test::mean_heading_error_deg(cal_fix, c_fix);
  const double other_raw = test::mean_heading_error_deg(eval_raw, c_raw), other_fix = test::mean_heading_error_deg(eval_fix, c_fix);
  const double other_cal_only = test::mean_heading_error_deg(eval_fix, c_raw);
  std::printf("Nexus5 RunningHand offset %.1f ± %.1f ms, RunningPocket %.1f ± %.1f ms\n", ec.offset_s * 1e3,
              ec.stddev_s * 1e3, ee.offset_s * 1e3, ee.stddev_s * 1e3);
  std::printf("mean heading error (deg), affine fit on RunningHand:\n"
              "  on RunningHand:   uncorrected %.2f, corrected %.2f\n"
              "  on RunningPocket: uncorrected %.2f, corrected %.2f (uncorrected calibration, corrected rows %.2f)\n",
              same_raw, same_fix, other_raw, other_fix, other_cal_only);
  // The lag turns into a heading error of ω_z·δ per sample; removing it must help
  // on the recording itself and on the other one.
  CHECK(same_fix < same_raw);
  CHECK(other_fix < other_raw);
}
