// Accuracy benchmark: heading error after calibration, cross-trajectory (the
// paper's test): calibrate on one walk (scenario × coverage), evaluate on a
// DIFFERENT walk (Scenario::validation: 8 headings 45° apart, ±5° tilt, 80 s)
// with the same sensor.
//
// Simulation (include/magcal/simulate.hpp, 50 Hz): random sensor errors with soft
// iron on (hard iron ±10–60 µT, scale 0.85–1.15, symmetric soft iron ±0.03,
// non-orthogonality ±1.15°), white noise 0.3 µT; reference heading noise 1°, tilt
// noise 0.5°. Earth field: IGRF-14 at Calgary (51.05° N, 114.07° W, 1045 m,
// 2025.5), loaded from data/magnetic. Initial headings of the calibration and the
// validation walks are drawn per seed (uniform 0–360°).
//
// Metrics on the validation walk, |ψ_mag − ψ_ref| (heading.hpp heading_error):
//  - calibration-only: the calibrated NOISE-FREE reading with the TRUE attitude
//    (what the calibration itself costs);
//  - per-sample: the calibrated noisy reading with the reference attitude (what a
//    user would see against the reference; has a floor of ≈1.5° from the noise).
// mean = mean over seeds of the per-seed mean |error|; rms and p95 over all
// validation samples of all seeds. fail = fits whose status was not ok (their
// returned calibration, identity when no fit was possible, is still evaluated).
// Coverage thresholds are reported but not enforced (enforce_coverage = false),
// so that every method is measured at every coverage.
//
// Second table (issue #5, "disturbed calibration data"): the same calibration
// walk of the same sensor with and without transient disturbances: 10 % of the
// samples (whole 1 s slots of the walk, drawn per seed without replacement) carry
// an extra 20 µT field, world-fixed, in a random direction per burst (walking past
// a car). Per seed the calibration-only mean error on the validation walk of
// (a) the plain fit on the clean walk, (b) the robust fit (FitOptions::robust,
// Huber IRLS + 5σ cut-off) on the disturbed walk, (c) the plain fit on the
// disturbed walk; the table shows their means over seeds and the mean and worst
// per-seed |(b) − (a)| and |(c) − (a)|, and the same for (d) the "oracle", the
// plain fit of the clean walk without the disturbed slots (a perfect detector:
// how far merely losing those 10 % of the samples moves the result).
//
// Third table (issue 13, "other places on earth"): the same sensor model and
// noise at other sites (IGRF-14, 2025.5): Calgary again for comparison, the
// equator (0°, 50° W: horizontal field ≈ 27 µT, inclination ≈ 0), 69.6° N
// (Tromsø: H ≈ 11 µT, inclination ≈ 78°), the South Atlantic anomaly (30° S,
// 40° W: F ≈ 23 µT), and Calgary with a constant +2° bias of the calibration
// walk's reference heading (ReferenceErrors::heading_bias_deg; the validation
// walk's reference has no bias, so a fit that absorbs the bias shows it). For
// each site and calibration walk (dangling 70°/20°, hand-held 90°/20°, pocket
// 70°/40°, tumble) and method (auto, affine, diagonal): calibration-only and
// per-sample errors as in the first table, the per-sample floor (the TRUE
// calibration applied to the noisy validation readings with the reference
// attitude), and how many seeds get magcal calibrate's verdict "passed"
// (calibrate.hpp judge_fit with the default FitOptions coverage rule and
// QualityLimits, on the calibration walk) with the check that failed most often.
//
// Usage: bench_accuracy [--seeds N] [--quick] [--markdown] [--threads N] [--auto-gate G]
//   --quick: 3 seeds, 4 rows and 1 disturbance row (a smoke run); results do not
//   depend on --threads.
//   --auto-gate G: also print "auto-gate", a PROTOTYPE of the automatic choice with
//   the model-error significance gate G instead of model_choice.hpp's 3.
//   --disturbed-only: only the second table; --row R: only its row R (0-based:
//   dangling, handheld, pocket, tumble); --detail: per-seed lines of the second
//   table (model kinds, errors, the "oracle" fit of the clean walk without the
//   disturbed slots, fits with the kind fixed to the clean choice, noise σ, IRLS
//   iterations, down-weighted and missed disturbed samples).
//   --sites-only: only the third table (--quick: the dangling walk only).
#include "magcal/calibrate.hpp"
#include "magcal/robust_fit.hpp"
#include "magcal/heading.hpp"
#include "magcal/quality.hpp"
#include "magcal/reference_field.hpp"
#include "magcal/simulate.hpp"

#include "transient_bursts.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <thread>
#include <vector>

using namespace magcal;
using magcal::bench::transient_bursts;

namespace {

constexpr int kMethods = 7;
// auto first, then the fixed kinds, then the prototype choice (printed only with --auto-gate).
const char* const kMethodNames[kMethods] = {"auto", "affine", "diagonal", "bias", "sphere", "ellipsoid", "auto-gate"};
const FitKind kFixed[kMethods - 1] = {FitKind::affine, FitKind::diagonal, FitKind::bias, FitKind::sphere,
                                      FitKind::ellipsoid};

struct Row {
  Scenario scenario;
  double turn_deg;   ///< heading turn (handheld: corner angle; tumble: unused)
  double swing_deg;  ///< pitch/roll change, peak to peak (tumble: unused)
};

/// Errors of one (row, seed, method): |heading error| (deg) per validation sample.
struct MethodErrors {
  std::vector<float> calib_only_deg, per_sample_deg;
  bool ok{true};
};

struct SeedResult {
  std::array<MethodErrors, kMethods> m;
  FitKind auto_kind{FitKind::affine};
  FitKind proto_kind{FitKind::affine};
};

/// PROTOTYPE of a change to the automatic choice (model_choice.hpp is not
/// edited here): the same score as CalibrationAccumulator::solve (predicted
/// variance + model-error bias² against every richer fit), but the bias² counts
/// when Δ² > gate·(var_ref − var_m) instead of the fixed 3. gate = 3 reproduces
/// auto. Uses the same errors-in-variables σ as `auto_fit`.
FitKind prototype_choice(const CalibrationAccumulator<double>& acc, const FitResult<double>& auto_fit, double gate) {
  const FitKind order[3] = {FitKind::affine, FitKind::diagonal, FitKind::bias};
  const EvaluationAttitudes<double> ev;
  const Eigen::Vector3d F = acc.mean_field_ned();
  const int ne = ev.count();
  detail::ModelFit<double> fits[3];
  std::vector<double> var[3];
  for (int i = 0; i < 3; ++i) {
    fits[i] = acc.solve_model(order[i], default_rank_tolerance<double>(), auto_fit.mag_noise_uT);
    if (fits[i].status == Status::ok) {
      var[i].resize(static_cast<std::size_t>(ne));
      predicted_heading_variance(fits[i].cal, fits[i].cov, F, ev, var[i].data());
    }
  }
  int best = -1;
  double best_score = 0;
  for (int i = 0; i < 3; ++i) {
    if (fits[i].status != Status::ok) continue;
    double bias2 = 0, mean_var = 0;
    for (int j = 0; j < ne; ++j) mean_var += var[i][static_cast<std::size_t>(j)] / ne;
    for (int rr = 0; rr < i; ++rr) {
      if (fits[rr].status != Status::ok) continue;
      double d2 = 0, dv = 0;
      for (int j = 0; j < ne; ++j) {
        const double d = heading_difference(fits[i].cal, fits[rr].cal, ev.attitude(j), F);
        d2 += d * d;
        dv += var[rr][static_cast<std::size_t>(j)] - var[i][static_cast<std::size_t>(j)];
      }
      d2 /= ne;
      dv = std::max(0.0, dv / ne);
      if (d2 > gate * dv) bias2 = std::max(bias2, d2 - dv);
    }
    const double score = mean_var + bias2;
    if (best < 0 || score < best_score) { best = i; best_score = score; }
  }
  return best < 0 ? auto_fit.kind : order[best];
}

/// The fit magcal calibrate makes (calibrate.hpp solve_and_judge: refitted with the reference tilt noise
/// the first fit's residuals show), with `o` (coverage not enforced: every method at every coverage).
FitResult<double> product_fit(const CalibrationAccumulator<double>& acc, const std::vector<Sample<double>>& samples,
                              const FitOptions<double>& o) {
  return solve_and_judge([&acc](const FitOptions<double>& f) { return acc.solve(f); }, o, QualityLimits<double>{},
                         quality_pass_over(samples))
      .fit;
}

SeedResult run_one(const Row& row, std::uint64_t seed, const Eigen::Vector3d& field_ned_uT, double gate) {
  SimRng hrng = SimRng::stream(seed, 100);
  SimConfig cal;
  cal.trajectory = default_trajectory(row.scenario);
  if (row.scenario != Scenario::tumble) {
    cal.trajectory.heading_turn_deg = row.turn_deg;
    cal.trajectory.swing_deg = row.swing_deg;
  }
  cal.trajectory.initial_heading_deg = hrng.uniform(0, 360);
  const SimLog log = simulate(cal, field_ned_uT, seed);

  SimConfig val;
  val.trajectory = default_trajectory(Scenario::validation);
  val.trajectory.initial_heading_deg = hrng.uniform(0, 360);
  val.sensor = log.sensor;  // the same magnetometer, a different walk and noise
  const SimLog vlog = simulate(val, field_ned_uT, seed ^ 0x5A5A5A5A5A5A5A5AULL);

  const std::vector<Sample<double>> samples = to_samples<double>(log);
  CalibrationAccumulator<double> acc;
  for (const Sample<double>& s : samples) acc.add(s);
  FitOptions<double> opt;
  opt.enforce_coverage = false;

  std::array<Calibration<double>, kMethods> cals;
  SeedResult r;
  {
    const FitResult<double> f = product_fit(acc, samples, opt);
    cals[0] = f.calibration;
    r.m[0].ok = f.ok();
    r.auto_kind = f.kind;
  }
  for (int i = 1; i < kMethods - 1; ++i) {
    FitOptions<double> o = opt;
    o.kind = kFixed[i - 1];
    const FitResult<double> f = product_fit(acc, samples, o);
    cals[i] = f.calibration;
    r.m[i].ok = f.ok();
  }
  const int nm = gate > 0 ? kMethods : kMethods - 1;
  if (gate > 0) {
    const FitKind k = prototype_choice(acc, acc.solve(opt), gate);
    const int idx = k == FitKind::affine ? 1 : k == FitKind::diagonal ? 2 : 3;
    cals[kMethods - 1] = cals[idx];
    r.m[kMethods - 1].ok = r.m[idx].ok;
    r.proto_kind = k;
  }
  const double D = declination_of(field_ned_uT);
  for (int i = 0; i < nm; ++i) {
    MethodErrors& e = r.m[i];
    e.calib_only_deg.reserve(vlog.samples.size());
    e.per_sample_deg.reserve(vlog.samples.size());
    for (const SimSample& s : vlog.samples) {
      const Eigen::Vector3d clean = cals[i].apply(vlog.sensor.distort(s.field_body_uT));
      e.calib_only_deg.push_back(static_cast<float>(std::abs(rad_to_deg(heading_error(clean, s.q_true, D)))));
      const Eigen::Vector3d noisy = cals[i].apply(s.mag_raw_uT);
      e.per_sample_deg.push_back(static_cast<float>(std::abs(rad_to_deg(heading_error(noisy, s.q_ref, D)))));
    }
  }
  return r;
}

/// Calibration-only mean |heading error| (deg) of `cal` on the validation walk.
double calib_only_mean_deg(const Calibration<double>& cal, const SimLog& vlog, double D) {
  double sum = 0;
  for (const SimSample& s : vlog.samples)
    sum += std::abs(rad_to_deg(heading_error(cal.apply(vlog.sensor.distort(s.field_body_uT)), s.q_true, D)));
  return sum / double(vlog.samples.size());
}

struct DisturbedResult {
  double clean_deg{0}, robust_deg{0}, plain_deg{0};  ///< calibration-only mean |error|
  double oracle_deg{0};  ///< plain fit of the clean walk without the disturbed slots
  long disturbed_samples{0}, samples{0};
  long downweighted{0};  ///< samples the robust fit down-weighted or rejected
  bool ok_clean{true}, ok_robust{true}, ok_plain{true};
  // --detail only:
  FitKind kind_clean{FitKind::affine}, kind_robust{FitKind::affine}, kind_plain{FitKind::affine};
  FitKind kind_oracle{FitKind::affine};  ///< auto choice of the oracle fit
  double robust_fixed_deg{0};  ///< robust fit on the disturbed walk with the kind fixed to kind_clean
  double oracle_fixed_deg{0};  ///< oracle with the kind fixed to kind_clean
  double noise_clean_uT{0}, noise_robust_uT{0};
  int iterations{0};
  bool converged{false};
  long missed{0};  ///< disturbed samples within the 5σ cut of the final robust fit
};

DisturbedResult run_disturbed(const Row& row, std::uint64_t seed, const Eigen::Vector3d& field_ned_uT, bool detail) {
  SimRng hrng = SimRng::stream(seed, 100);
  SimConfig cal;
  cal.trajectory = default_trajectory(row.scenario);
  if (row.scenario != Scenario::tumble) {
    cal.trajectory.heading_turn_deg = row.turn_deg;
    cal.trajectory.swing_deg = row.swing_deg;
  }
  cal.trajectory.initial_heading_deg = hrng.uniform(0, 360);
  const SimLog clean = simulate(cal, field_ned_uT, seed);
  SimRng drng = SimRng::stream(seed, 200);
  SimConfig dcfg = cal;
  dcfg.sensor = clean.sensor;
  dcfg.disturbances = transient_bursts(cal.trajectory.duration_s, 0.10, 20.0, drng);
  const SimLog disturbed = simulate(dcfg, field_ned_uT, seed);  // same seed: same noise, same reference errors

  SimConfig val;
  val.trajectory = default_trajectory(Scenario::validation);
  val.trajectory.initial_heading_deg = hrng.uniform(0, 360);
  val.sensor = clean.sensor;
  const SimLog vlog = simulate(val, field_ned_uT, seed ^ 0x5A5A5A5A5A5A5A5AULL);
  const double D = declination_of(field_ned_uT);

  FitOptions<double> opt;
  opt.enforce_coverage = false;
  FitOptions<double> robust = opt;
  robust.robust = true;
  const std::vector<Sample<double>> cs = to_samples<double>(clean), ds = to_samples<double>(disturbed);
  const FitResult<double> fc = fit_calibration(cs, opt);
  const FitResult<double> fr = fit_calibration(ds, robust);
  const FitResult<double> fp = fit_calibration(ds, opt);
  DisturbedResult r;
  r.clean_deg = calib_only_mean_deg(fc.calibration, vlog, D);
  r.robust_deg = calib_only_mean_deg(fr.calibration, vlog, D);
  r.plain_deg = calib_only_mean_deg(fp.calibration, vlog, D);
  r.ok_clean = fc.ok();
  r.ok_robust = fr.ok();
  r.ok_plain = fp.ok();
  r.downweighted = fr.robust.downweighted;
  r.samples = static_cast<long>(disturbed.samples.size());
  for (const SimSample& s : disturbed.samples) r.disturbed_samples += s.disturbance_body_uT.squaredNorm() > 0 ? 1 : 0;
  std::vector<Sample<double>> os;  // the clean walk without the disturbed slots
  for (std::size_t i = 0; i < cs.size(); ++i)
    if (!(disturbed.samples[i].disturbance_body_uT.squaredNorm() > 0)) os.push_back(cs[i]);
  const FitResult<double> fo = fit_calibration(os, opt);
  r.oracle_deg = calib_only_mean_deg(fo.calibration, vlog, D);
  if (detail) {
    r.kind_clean = fc.kind;
    r.kind_robust = fr.kind;
    r.kind_plain = fp.kind;
    r.noise_clean_uT = fc.mag_noise_uT;
    r.noise_robust_uT = fr.mag_noise_uT;
    r.iterations = fr.robust.iterations;
    r.converged = fr.robust.converged;
    r.kind_oracle = fo.kind;
    FitOptions<double> fixed = opt;
    fixed.kind = fc.kind;
    r.oracle_fixed_deg = calib_only_mean_deg(fit_calibration(os, fixed).calibration, vlog, D);
    fixed.robust = true;
    r.robust_fixed_deg = calib_only_mean_deg(fit_calibration(ds, fixed).calibration, vlog, D);
    // Disturbed samples the final robust fit would not cut at 5σ.
    Eigen::Matrix<double, Eigen::Dynamic, 3> res(static_cast<Eigen::Index>(ds.size()), 3);
    for (std::size_t i = 0; i < ds.size(); ++i)
      res.row(static_cast<Eigen::Index>(i)) = (ds[i].field_body_uT() - fr.calibration.apply(ds[i].mag_raw_uT)).transpose();
    const std::vector<double> e = standardized_residuals<double, 3>(res);
    for (std::size_t i = 0; i < ds.size(); ++i)
      if (disturbed.samples[i].disturbance_body_uT.squaredNorm() > 0 && e[i] <= 5.0) ++r.missed;
  }
  return r;
}

/// A place on earth for the third table, and the calibration walk's reference heading bias there.
struct Site {
  const char* name;
  double lat_deg, lon_deg, alt_m;
  double reference_heading_bias_deg;  ///< constant bias of the calibration walk's reference heading
};

constexpr int kSiteMethods = 3;  // auto, affine, diagonal
const char* const kSiteMethodNames[kSiteMethods] = {"auto", "affine", "diagonal"};

/// One (site, walk, seed): errors per validation sample of each method and of the
/// true calibration (the per-sample floor), and each method's quality verdict.
struct SiteSeedResult {
  std::array<MethodErrors, kSiteMethods> m;
  std::vector<float> floor_deg;  ///< true calibration, noisy reading, reference attitude
  std::array<bool, kSiteMethods> passed{};
  std::array<std::string, kSiteMethods> failed;  ///< names of the failed checks, comma separated
};

SiteSeedResult run_site(const Row& row, const Site& site, std::uint64_t seed, const Eigen::Vector3d& field_ned_uT) {
  SimRng hrng = SimRng::stream(seed, 100);
  SimConfig cal;
  cal.trajectory = default_trajectory(row.scenario);
  if (row.scenario != Scenario::tumble) {
    cal.trajectory.heading_turn_deg = row.turn_deg;
    cal.trajectory.swing_deg = row.swing_deg;
  }
  cal.trajectory.initial_heading_deg = hrng.uniform(0, 360);
  cal.reference.heading_bias_deg = site.reference_heading_bias_deg;
  const SimLog log = simulate(cal, field_ned_uT, seed);

  SimConfig val;
  val.trajectory = default_trajectory(Scenario::validation);
  val.trajectory.initial_heading_deg = hrng.uniform(0, 360);
  val.sensor = log.sensor;
  const SimLog vlog = simulate(val, field_ned_uT, seed ^ 0x5A5A5A5A5A5A5A5AULL);

  const std::vector<Sample<double>> samples = to_samples<double>(log);
  CalibrationAccumulator<double> acc;
  for (const Sample<double>& s : samples) acc.add(s);
  FitOptions<double> opt;
  opt.enforce_coverage = false;
  SiteSeedResult r;
  const double D = declination_of(field_ned_uT);
  const Calibration<double> truth = vlog.truth_calibration();
  r.floor_deg.reserve(vlog.samples.size());
  for (const SimSample& s : vlog.samples)
    r.floor_deg.push_back(static_cast<float>(std::abs(rad_to_deg(heading_error(truth.apply(s.mag_raw_uT), s.q_ref, D)))));
  for (int i = 0; i < kSiteMethods; ++i) {
    FitOptions<double> o = opt;
    if (i > 0) o.kind = i == 1 ? FitKind::affine : FitKind::diagonal;
    const FitResult<double> f = product_fit(acc, samples, o);
    MethodErrors& e = r.m[i];
    e.ok = f.ok();
    e.calib_only_deg.reserve(vlog.samples.size());
    e.per_sample_deg.reserve(vlog.samples.size());
    for (const SimSample& s : vlog.samples) {
      const Eigen::Vector3d clean = f.calibration.apply(vlog.sensor.distort(s.field_body_uT));
      e.calib_only_deg.push_back(static_cast<float>(std::abs(rad_to_deg(heading_error(clean, s.q_true, D)))));
      const Eigen::Vector3d noisy = f.calibration.apply(s.mag_raw_uT);
      e.per_sample_deg.push_back(static_cast<float>(std::abs(rad_to_deg(heading_error(noisy, s.q_ref, D)))));
    }
    // The verdict magcal calibrate gives (calibrate.hpp judge_fit: the paper's coverage rule with the
    // σ rescue, the quality checks against the fitted local field, the heading σ at tilts up to 20°).
    FitOptions<double> judged = o;
    judged.enforce_coverage = true;
    const CalibrationVerdict<double> v = judge_fit(f, judged, QualityLimits<double>{}, quality_pass_over(samples));
    r.passed[static_cast<std::size_t>(i)] = v.fit_usable() && v.passed();
    for (const QualityCheck& c : v.checks().checks)
      if (!c.passed) r.failed[static_cast<std::size_t>(i)] += (r.failed[static_cast<std::size_t>(i)].empty() ? "" : ",") + c.name;
  }
  return r;
}

struct Stats {
  double mean{0}, rms{0}, p95{0};
};

/// mean over seeds of per-seed means; rms and p95 over the pooled samples.
Stats stats(const std::vector<const std::vector<float>*>& per_seed) {
  Stats s;
  std::vector<float> pooled;
  double sum2 = 0;
  for (const std::vector<float>* v : per_seed) {
    double sum = 0;
    for (float x : *v) {
      sum += x;
      sum2 += double(x) * x;
    }
    s.mean += sum / double(v->size());
    pooled.insert(pooled.end(), v->begin(), v->end());
  }
  s.mean /= double(per_seed.size());
  s.rms = std::sqrt(sum2 / double(pooled.size()));
  const std::size_t k = static_cast<std::size_t>(std::ceil(0.95 * double(pooled.size()))) - 1;
  std::nth_element(pooled.begin(), pooled.begin() + static_cast<std::ptrdiff_t>(k), pooled.end());
  s.p95 = pooled[k];
  return s;
}

std::string fmt_row_label(const Row& r) {
  char b[64];
  if (r.scenario == Scenario::tumble)
    std::snprintf(b, sizeof b, "%-9s %5s %5s", to_string(r.scenario), "all", "all");
  else
    std::snprintf(b, sizeof b, "%-9s %5.0f %5.0f", to_string(r.scenario), r.turn_deg, r.swing_deg);
  return b;
}

int usage(const char* argv0) {
  std::fprintf(stderr, "usage: %s [--seeds N] [--quick] [--markdown] [--threads N] [--auto-gate G] [--disturbed-only] [--row R] [--detail] [--sites-only]\n", argv0);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 20;
  bool quick = false, markdown = false, seeds_given = false, disturbed_only = false, detail = false, sites_only = false;
  int only_row = -1;  // --row R: only disturbed row R (0-based)
  double gate = 0;  // > 0: print the prototype choice
  unsigned threads = std::max(1u, std::min(2u, std::thread::hardware_concurrency()));
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick")) quick = true;
    else if (!std::strcmp(argv[i], "--markdown")) markdown = true;
    else if (!std::strcmp(argv[i], "--disturbed-only")) disturbed_only = true;
    else if (!std::strcmp(argv[i], "--sites-only")) sites_only = true;
    else if (!std::strcmp(argv[i], "--detail")) detail = true;
    else if (!std::strcmp(argv[i], "--row") && i + 1 < argc) {
      only_row = std::atoi(argv[++i]);
      if (only_row < 0) return usage(argv[0]);
    }
    else if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc) {
      seeds = std::atoi(argv[++i]);
      seeds_given = true;
      if (seeds < 1) return usage(argv[0]);
    } else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) {
      const int t = std::atoi(argv[++i]);
      if (t < 1) return usage(argv[0]);
      threads = static_cast<unsigned>(t);
    } else if (!std::strcmp(argv[i], "--auto-gate") && i + 1 < argc) {
      gate = std::atof(argv[++i]);
      if (!(gate > 0)) return usage(argv[0]);
    } else return usage(argv[0]);
  }
  if (quick && !seeds_given) seeds = 3;

  // Earth field: IGRF-14 at Calgary.
  Eigen::Vector3d field_ned_uT;
  // Third table: the sites (IGRF-14, 2025.5) and their fields.
  const std::vector<Site> sites = {{"Calgary", 51.05, -114.07, 1045.0, 0.0},
                                   {"equator", 0.0, -50.0, 0.0, 0.0},
                                   {"Tromso 69.6N", 69.6, 18.9, 0.0, 0.0},
                                   {"South Atlantic", -30.0, -40.0, 0.0, 0.0},
                                   {"Calgary, ref +2 deg", 51.05, -114.07, 1045.0, 2.0}};
  std::vector<Eigen::Vector3d> site_fields;
  try {
    const ReferenceField model = ReferenceField::load("igrf14", {MAGCAL_SOURCE_DATA_DIR "/magnetic"});
    field_ned_uT = model.evaluate(2025.5, 51.05, -114.07, 1045.0).ned_nT / 1000.0;
    for (const Site& st : sites) site_fields.push_back(model.evaluate(2025.5, st.lat_deg, st.lon_deg, st.alt_m).ned_nT / 1000.0);
  } catch (const ReferenceFieldError& e) {
    std::fprintf(stderr, "bench_accuracy: %s\n", e.what());
    return 1;
  }

  std::vector<Row> rows;
  if (disturbed_only || sites_only) {
  } else if (quick) {
    rows = {{Scenario::dangling, 70, 20}, {Scenario::handheld, 90, 20}, {Scenario::pocket, 70, 40},
            {Scenario::tumble, 0, 0}};
  } else {
    for (double turn : {30.0, 50.0, 70.0, 90.0, 180.0, 360.0})
      for (double swing : {5.0, 10.0, 20.0, 30.0}) rows.push_back({Scenario::dangling, turn, swing});
    for (double swing : {5.0, 10.0, 20.0, 30.0}) rows.push_back({Scenario::handheld, 90, swing});
    for (double turn : {30.0, 70.0, 180.0, 360.0})
      for (double swing : {20.0, 40.0}) rows.push_back({Scenario::pocket, turn, swing});
    rows.push_back({Scenario::tumble, 0, 0});
  }

  const double F = field_ned_uT.norm(), H = field_ned_uT.head<2>().norm();
  const char* lead = markdown ? "" : "# ";
  std::printf("%sbench_accuracy: %d seeds/row, %zu rows, validation = Scenario::validation (8 headings, +-5 deg tilt, 80 s)\n",
              lead, seeds, rows.size());
  std::printf("%sfield IGRF-14 Calgary 2025.5: N %.2f E %.2f D %.2f uT (F %.2f, H %.2f, I %.2f deg, D %.2f deg)\n", lead,
              field_ned_uT.x(), field_ned_uT.y(), field_ned_uT.z(), F, H, rad_to_deg(inclination_of(field_ned_uT)),
              rad_to_deg(declination_of(field_ned_uT)));
  std::printf("%ssensor: soft iron on, noise 0.3 uT; reference: heading noise 1 deg, tilt noise 0.5 deg; 50 Hz\n", lead);
  std::printf("%sheading error |deg|: calib = noise-free reading + true attitude; sample = noisy reading + reference attitude\n",
              lead);
  if (rows.empty()) {
  } else if (markdown) {
    std::printf("\n| scenario | turn° | swing° | method | calib mean | calib rms | calib p95 | sample mean | sample rms | sample p95 | fail |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  } else {
    std::printf("%-9s %5s %5s %-9s | %7s %7s %7s | %7s %7s %7s | %4s\n", "scenario", "turn", "swing", "method",
                "c.mean", "c.rms", "c.p95", "s.mean", "s.rms", "s.p95", "fail");
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::string> histograms;
  for (const Row& row : rows) {
    std::vector<SeedResult> res(static_cast<std::size_t>(seeds));
    std::atomic<int> next{0};
    auto worker = [&]() {
      for (int k = next++; k < seeds; k = next++)
        res[static_cast<std::size_t>(k)] = run_one(row, 1000u + static_cast<std::uint64_t>(k), field_ned_uT, gate);
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();

    for (int m = 0; m < (gate > 0 ? kMethods : kMethods - 1); ++m) {
      std::vector<const std::vector<float>*> c, s;
      int fails = 0;
      for (const SeedResult& r : res) {
        c.push_back(&r.m[m].calib_only_deg);
        s.push_back(&r.m[m].per_sample_deg);
        fails += r.m[m].ok ? 0 : 1;
      }
      const Stats sc = stats(c), ss = stats(s);
      const std::string label = fmt_row_label(row);
      if (markdown) {
        char a[32] = "all", b[32] = "all";
        if (row.scenario != Scenario::tumble) {
          std::snprintf(a, sizeof a, "%.0f", row.turn_deg);
          std::snprintf(b, sizeof b, "%.0f", row.swing_deg);
        }
        std::printf("| %s | %s | %s | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %d |\n", to_string(row.scenario), a,
                    b, kMethodNames[m], sc.mean, sc.rms, sc.p95, ss.mean, ss.rms, ss.p95, fails);
      } else {
        std::printf("%s %-9s | %7.2f %7.2f %7.2f | %7.2f %7.2f %7.2f | %4d\n", label.c_str(), kMethodNames[m], sc.mean,
                    sc.rms, sc.p95, ss.mean, ss.rms, ss.p95, fails);
      }
    }
    int hist[3] = {0, 0, 0};
    for (const SeedResult& r : res)
      hist[r.auto_kind == FitKind::affine ? 0 : r.auto_kind == FitKind::diagonal ? 1 : 2]++;
    char h[160];
    std::snprintf(h, sizeof h, "%s auto chose: affine %d, diagonal %d, bias %d", fmt_row_label(row).c_str(), hist[0],
                  hist[1], hist[2]);
    histograms.push_back(h);
    if (!markdown) std::printf("%s\n", h);
    if (gate > 0) {
      int hp[3] = {0, 0, 0};
      for (const SeedResult& r : res)
        hp[r.proto_kind == FitKind::affine ? 0 : r.proto_kind == FitKind::diagonal ? 1 : 2]++;
      std::snprintf(h, sizeof h, "%s auto-gate %g chose: affine %d, diagonal %d, bias %d", fmt_row_label(row).c_str(),
                    gate, hp[0], hp[1], hp[2]);
      histograms.push_back(h);
      if (!markdown) std::printf("%s\n", h);
    }
    std::fflush(stdout);
  }
  if (markdown && !rows.empty()) {
    std::printf("\nAuto choice per row (of %d seeds):\n\n```\n", seeds);
    for (const std::string& h : histograms) std::printf("%s\n", h.c_str());
    std::printf("```\n");
  }

  // ---- disturbed calibration data (issue #5) ----
  std::vector<Row> drows;
  if (!sites_only) drows.push_back({Scenario::dangling, 70, 20});
  if (!quick && !sites_only) {
    drows.push_back({Scenario::handheld, 90, 20});
    drows.push_back({Scenario::pocket, 70, 40});
    drows.push_back({Scenario::tumble, 0, 0});
  }
  if (only_row >= 0) {
    if (only_row >= static_cast<int>(drows.size())) return usage(argv[0]);
    drows = {drows[static_cast<std::size_t>(only_row)]};
  }
  if (!drows.empty()) {
    std::printf("\n%sdisturbed calibration walk: 10%% of the samples (1 s bursts) with an extra 20 uT world-fixed field; "
                "calibration-only mean |heading error| (deg) on the validation walk, auto model choice, %d seeds/row\n",
                lead, seeds);
    std::printf("%sclean = plain fit on the clean walk; robust / plain = fit on the disturbed walk with / without "
                "FitOptions::robust; oracle = plain fit on the clean walk without the disturbed slots; diff = per-seed |fit - clean|\n",
                lead);
    if (markdown) {
      std::printf("\n| scenario | turn° | swing° | clean | robust | plain | robust diff mean | robust diff worst | plain diff mean | plain diff worst | oracle diff mean | oracle diff worst | disturbed samples | down-weighted | fail |\n");
      std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    } else {
      std::printf("%-9s %5s %5s | %6s %6s %6s | %9s %9s | %9s %9s | %9s %9s | %6s %6s | %4s\n", "scenario", "turn", "swing",
                  "clean", "robust", "plain", "r.diff", "r.worst", "p.diff", "p.worst", "o.diff", "o.worst", "dist%", "down%",
                  "fail");
    }
  }
  for (const Row& row : drows) {
    std::vector<DisturbedResult> res(static_cast<std::size_t>(seeds));
    std::atomic<int> next{0};
    auto worker = [&]() {
      for (int k = next++; k < seeds; k = next++)
        res[static_cast<std::size_t>(k)] = run_disturbed(row, 1000u + static_cast<std::uint64_t>(k), field_ned_uT, detail);
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();
    double c = 0, rb = 0, pl = 0, rd = 0, rw = 0, pd = 0, pw = 0, od = 0, ow = 0, dist = 0, down = 0;
    int fails = 0;
    for (const DisturbedResult& r : res) {
      c += r.clean_deg / seeds;
      rb += r.robust_deg / seeds;
      pl += r.plain_deg / seeds;
      const double a = std::abs(r.robust_deg - r.clean_deg), b = std::abs(r.plain_deg - r.clean_deg);
      rd += a / seeds;
      pd += b / seeds;
      rw = std::max(rw, a);
      pw = std::max(pw, b);
      const double o = std::abs(r.oracle_deg - r.clean_deg);
      od += o / seeds;
      ow = std::max(ow, o);
      dist += 100.0 * double(r.disturbed_samples) / double(r.samples) / seeds;
      down += 100.0 * double(r.downweighted) / double(r.samples) / seeds;
      fails += (r.ok_clean ? 0 : 1) + (r.ok_robust ? 0 : 1) + (r.ok_plain ? 0 : 1);
    }
    char a[32] = "all", b[32] = "all";
    if (row.scenario != Scenario::tumble) {
      std::snprintf(a, sizeof a, "%.0f", row.turn_deg);
      std::snprintf(b, sizeof b, "%.0f", row.swing_deg);
    }
    if (markdown)
      std::printf("| %s | %s | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.1f%% | %.1f%% | %d |\n",
                  to_string(row.scenario), a, b, c, rb, pl, rd, rw, pd, pw, od, ow, dist, down, fails);
    else
      std::printf("%s | %6.2f %6.2f %6.2f | %9.2f %9.2f | %9.2f %9.2f | %9.2f %9.2f | %5.1f%% %5.1f%% | %4d\n",
                  fmt_row_label(row).c_str(), c, rb, pl, rd, rw, pd, pw, od, ow, dist, down, fails);
    if (detail) {
      std::printf("%sseed: kind clean/robust/plain/oracle | clean robust |r-c| | oracle |o-c| | fixed-kind robust, oracle "
                  "| noise clean robust (uT) | it conv down missed\n", lead);
      for (int k = 0; k < seeds; ++k) {
        const DisturbedResult& r = res[static_cast<std::size_t>(k)];
        std::printf("%s%4d: %-8s %-8s %-8s %-8s | %6.3f %6.3f %6.3f | %6.3f %6.3f | %6.3f %6.3f | %5.3f %5.3f | %2d %d %5ld %4ld\n",
                    lead, 1000 + k, to_string(r.kind_clean), to_string(r.kind_robust), to_string(r.kind_plain),
                    to_string(r.kind_oracle), r.clean_deg, r.robust_deg, std::abs(r.robust_deg - r.clean_deg), r.oracle_deg,
                    std::abs(r.oracle_deg - r.clean_deg), r.robust_fixed_deg, r.oracle_fixed_deg, r.noise_clean_uT,
                    r.noise_robust_uT, r.iterations, r.converged ? 1 : 0, r.downweighted, r.missed);
      }
    }
    std::fflush(stdout);
  }
  // ---- other sites and a biased reference heading (issue 13) ----
  if (!disturbed_only) {
    std::vector<Row> srows = {{Scenario::dangling, 70, 20}};
    if (!quick) {
      srows.push_back({Scenario::handheld, 90, 20});
      srows.push_back({Scenario::pocket, 70, 40});
      srows.push_back({Scenario::tumble, 0, 0});
    }
    std::printf("\n%sother sites (IGRF-14 2025.5) and a +2 deg reference heading bias on the calibration walk; %d seeds/row; "
                "floor = true calibration, noisy reading, reference attitude; passed = seeds whose fit magcal calibrate "
                "accepts (judge_fit, default options and limits), with their calib mean and worst seed\n", lead, seeds);
    for (std::size_t k = 0; k < sites.size(); ++k) {
      const Eigen::Vector3d& f = site_fields[k];
      std::printf("%s%s: %.2f N %.2f E, %.0f m: N %.2f E %.2f D %.2f uT (F %.2f, H %.2f, I %.2f deg, D %.2f deg)%s\n", lead,
                  sites[k].name, sites[k].lat_deg, sites[k].lon_deg, sites[k].alt_m, f.x(), f.y(), f.z(), f.norm(),
                  f.head<2>().norm(), rad_to_deg(inclination_of(f)), rad_to_deg(declination_of(f)),
                  sites[k].reference_heading_bias_deg != 0 ? ", calibration reference heading biased" : "");
    }
    if (markdown) {
      std::printf("\n| site | F µT | H µT | I° | scenario | turn° | swing° | method | calib mean | sample mean | sample p95 | floor mean | passed | passed: calib mean | passed: worst seed | most failed check | fail |\n");
      std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    } else {
      std::printf("%-20s %5s %5s %6s %-9s %5s %5s %-8s | %7s %7s %7s %7s | %6s %6s %7s %-28s %4s\n", "site", "F", "H", "I",
                  "scenario", "turn", "swing", "method", "c.mean", "s.mean", "s.p95", "floor", "passed", "p.mean", "p.worst", "most failed check",
                  "fail");
    }
    for (std::size_t k = 0; k < sites.size(); ++k) {
      for (const Row& row : srows) {
        std::vector<SiteSeedResult> res(static_cast<std::size_t>(seeds));
        std::atomic<int> next{0};
        auto worker = [&]() {
          for (int j = next++; j < seeds; j = next++)
            res[static_cast<std::size_t>(j)] =
                run_site(row, sites[k], 1000u + static_cast<std::uint64_t>(j), site_fields[k]);
        };
        std::vector<std::thread> pool;
        for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
        worker();
        for (std::thread& t : pool) t.join();
        std::vector<const std::vector<float>*> fl;
        for (const SiteSeedResult& r : res) fl.push_back(&r.floor_deg);
        const Stats sf = stats(fl);
        const Eigen::Vector3d& f = site_fields[k];
        for (int m = 0; m < kSiteMethods; ++m) {
          std::vector<const std::vector<float>*> c, sm;
          int fails = 0, passed = 0;
          double passed_sum = 0, passed_worst = 0;  // per-seed calibration-only mean of the accepted seeds
          std::map<std::string, int> failed;
          for (const SiteSeedResult& r : res) {
            c.push_back(&r.m[static_cast<std::size_t>(m)].calib_only_deg);
            sm.push_back(&r.m[static_cast<std::size_t>(m)].per_sample_deg);
            fails += r.m[static_cast<std::size_t>(m)].ok ? 0 : 1;
            if (r.passed[static_cast<std::size_t>(m)]) {
              const std::vector<float>& e = r.m[static_cast<std::size_t>(m)].calib_only_deg;
              double sum = 0;
              for (float x : e) sum += x;
              const double seed_mean = e.empty() ? 0.0 : sum / static_cast<double>(e.size());
              ++passed;
              passed_sum += seed_mean;
              passed_worst = std::max(passed_worst, seed_mean);
            }
            const std::string& names = r.failed[static_cast<std::size_t>(m)];
            for (std::size_t a = 0; a < names.size();) {
              const std::size_t b = std::min(names.find(',', a), names.size());
              ++failed[names.substr(a, b - a)];
              a = b + 1;
            }
          }
          std::string worst = "-";
          int worst_n = 0;
          for (const auto& kv : failed)
            if (kv.second > worst_n) { worst = kv.first; worst_n = kv.second; }
          char wb[96];
          if (worst_n > 0) std::snprintf(wb, sizeof wb, "%s (%d)", worst.c_str(), worst_n);
          else std::snprintf(wb, sizeof wb, "-");
          const Stats sc = stats(c), ss = stats(sm);
          char pm[16] = "-", pw[16] = "-";
          if (passed > 0) {
            std::snprintf(pm, sizeof pm, "%.2f", passed_sum / passed);
            std::snprintf(pw, sizeof pw, "%.2f", passed_worst);
          }
          char a[32] = "all", b[32] = "all";
          if (row.scenario != Scenario::tumble) {
            std::snprintf(a, sizeof a, "%.0f", row.turn_deg);
            std::snprintf(b, sizeof b, "%.0f", row.swing_deg);
          }
          if (markdown)
            std::printf("| %s | %.1f | %.1f | %.1f | %s | %s | %s | %s | %.2f | %.2f | %.2f | %.2f | %d/%d | %s | %s | %s | %d |\n",
                        sites[k].name, f.norm(), f.head<2>().norm(), rad_to_deg(inclination_of(f)), to_string(row.scenario), a,
                        b, kSiteMethodNames[m], sc.mean, ss.mean, ss.p95, sf.mean, passed, seeds, pm, pw, wb, fails);
          else
            std::printf("%-20s %5.1f %5.1f %6.1f %-9s %5s %5s %-8s | %7.2f %7.2f %7.2f %7.2f | %3d/%-2d %6s %7s %-28s %4d\n",
                        sites[k].name, f.norm(), f.head<2>().norm(), rad_to_deg(inclination_of(f)), to_string(row.scenario), a,
                        b, kSiteMethodNames[m], sc.mean, ss.mean, ss.p95, sf.mean, passed, seeds, pm, pw, wb, fails);
        }
        std::fflush(stdout);
      }
    }
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr, "bench_accuracy: %.1f s with %u thread(s)\n", secs, threads);
  return 0;
}
