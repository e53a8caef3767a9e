// fit_calibration with FitOptions::robust on a walk with transient disturbances
// at high leverage (issue #5): the case of bench_accuracy's disturbed table,
// dangling walk 70° turn / 20° swing, seed 1012, where four of six 1 s bursts of
// 20 µT fall into 7 s of the walk. Plain Huber from the unweighted fit bends the
// affine model towards two of them far enough that the 5σ cut-off kept them
// (91 disturbed samples; calibration-only heading error 1.06° against 0.14°
// clean and 0.18° without the disturbed slots).
#include "magcal/robust_fit.hpp"
#include "magcal/heading.hpp"
#include "magcal/simulate.hpp"
#include "test_support.hpp"

#include "../bench/transient_bursts.hpp"

#include <cmath>
#include <vector>

using namespace magcal;
using magcal::bench::transient_bursts;

namespace {

// IGRF-14 at Calgary (51.05° N, 114.07° W, 1045 m, 2025.5), NED µT: the bench's field.
const Eigen::Vector3d kFieldNed_uT(15.81861670056314, 3.7742827320082379, 52.826603455923596);

struct Case {
  SimLog clean, disturbed, validation;
};

Case make_case(std::uint64_t seed) {
  Case c;
  SimRng hrng = SimRng::stream(seed, 100);
  SimConfig cal;
  cal.trajectory = default_trajectory(Scenario::dangling);
  cal.trajectory.heading_turn_deg = 70;
  cal.trajectory.swing_deg = 20;
  cal.trajectory.initial_heading_deg = hrng.uniform(0, 360);
  c.clean = simulate(cal, kFieldNed_uT, seed);
  SimRng drng = SimRng::stream(seed, 200);
  SimConfig dcfg = cal;
  dcfg.sensor = c.clean.sensor;
  dcfg.disturbances = transient_bursts(cal.trajectory.duration_s, 0.10, 20.0, drng);
  c.disturbed = simulate(dcfg, kFieldNed_uT, seed);
  SimConfig val;
  val.trajectory = default_trajectory(Scenario::validation);
  val.trajectory.initial_heading_deg = hrng.uniform(0, 360);
  val.sensor = c.clean.sensor;
  c.validation = simulate(val, kFieldNed_uT, seed ^ 0x5A5A5A5A5A5A5A5AULL);
  return c;
}

/// Calibration-only mean |heading error| (deg) on the validation walk.
double calib_only_mean_deg(const Calibration<double>& cal, const SimLog& vlog) {
  const double D = declination_of(kFieldNed_uT);
  double sum = 0;
  for (const SimSample& s : vlog.samples)
    sum += std::abs(rad_to_deg(heading_error(cal.apply(vlog.sensor.distort(s.field_body_uT)), s.q_true, D)));
  return sum / double(vlog.samples.size());
}

}  // namespace

TEST_CASE("robust fit rejects transient bursts at high leverage", "[fit][robust]") {
  const Case c = make_case(1012);
  REQUIRE(c.disturbed.status == Status::ok);
  // The oracle: the clean walk without the disturbed slots (a perfect detector).
  const std::vector<Sample<double>> cs = to_samples<double>(c.clean), ds = to_samples<double>(c.disturbed);
  std::vector<Sample<double>> os;
  long disturbed = 0;
  for (std::size_t i = 0; i < cs.size(); ++i) {
    if (c.disturbed.samples[i].disturbance_body_uT.squaredNorm() > 0) ++disturbed;
    else os.push_back(cs[i]);
  }
  REQUIRE(disturbed == 300);
  FitOptions<double> opt;
  opt.enforce_coverage = false;
  const FitResult<double> oracle = fit_calibration(os, opt);
  REQUIRE(oracle.ok());
  REQUIRE(oracle.kind == FitKind::affine);
  FitOptions<double> rob = opt;
  rob.robust = true;
  const FitResult<double> r = fit_calibration(ds, rob);
  INFO(r.auto_reason);
  REQUIRE(r.ok());
  CHECK(r.robust.used);
  CHECK(r.robust.converged);
  CHECK(r.kind == FitKind::affine);
  // Every disturbed sample is beyond the cut-off of the final fit (before: 91 kept).
  {
    Eigen::Matrix<double, Eigen::Dynamic, 3> res(static_cast<Eigen::Index>(ds.size()), 3);
    for (std::size_t i = 0; i < ds.size(); ++i)
      res.row(static_cast<Eigen::Index>(i)) = (ds[i].field_body_uT() - r.calibration.apply(ds[i].mag_raw_uT)).transpose();
    const std::vector<double> e = standardized_residuals<double, 3>(res);
    long kept = 0;
    for (std::size_t i = 0; i < ds.size(); ++i)
      if (c.disturbed.samples[i].disturbance_body_uT.squaredNorm() > 0 && !(e[i] > rob.huber.reject)) ++kept;
    CHECK(kept == 0);
  }
  const double e_oracle = calib_only_mean_deg(oracle.calibration, c.validation);
  const double e_robust = calib_only_mean_deg(r.calibration, c.validation);
  const double e_plain = calib_only_mean_deg(fit_calibration(ds, opt).calibration, c.validation);
  INFO("oracle " << e_oracle << "°, robust " << e_robust << "°, plain " << e_plain << "°");
  CHECK(e_plain > 1.0);                           // the disturbances matter
  CHECK(std::abs(e_robust - e_oracle) < 0.2);     // before: 1.06° against 0.18°
  CHECK(std::abs(e_robust - calib_only_mean_deg(fit_calibration(cs, opt).calibration, c.validation)) < 0.2);
}

TEST_CASE("robust auto choice is described on the final weights", "[fit][robust]") {
  const Case c = make_case(1012);
  const std::vector<Sample<double>> ds = to_samples<double>(c.disturbed);
  FitOptions<double> opt;
  opt.enforce_coverage = false;
  FitOptions<double> rob = opt;
  rob.robust = true;
  const FitResult<double> plain = fit_calibration(ds, opt), r = fit_calibration(ds, rob);
  REQUIRE(r.ok());
  REQUIRE(r.candidates.size() == 3);
  REQUIRE(plain.candidates.size() == 3);
  // With the prior the chosen kind is the richest one fitted (affine), reported
  // among the candidates.
  int best = -1;
  for (int i = 0; i < 3; ++i)
    if (r.candidates[static_cast<std::size_t>(i)].kind == r.kind) best = i;
  REQUIRE(best >= 0);
  CHECK(r.kind == FitKind::affine);
  CHECK(r.candidates[static_cast<std::size_t>(best)].status == Status::ok);
  // The scores are those of the re-weighted fit: the predicted variance of the
  // chosen model matches the result's own prediction (covariance of the weighted
  // fit), while the unweighted, disturbed fit predicts a variance inflated by the
  // outliers' residuals.
  const double var = r.candidates[static_cast<std::size_t>(best)].variance_deg2;
  CHECK(var == Approx(r.predicted_heading_sigma_deg * r.predicted_heading_sigma_deg).epsilon(1e-6));
  CHECK(plain.candidates[static_cast<std::size_t>(best)].variance_deg2 > var);
  CHECK(r.auto_reason.find("chose " + std::string(to_string(r.kind))) == 0);
}
