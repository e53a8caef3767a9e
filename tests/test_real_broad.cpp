// Real data: BROAD trials 02 and 05 (../shared/data/real/broad, PROVENANCE.md).
// The magnetometer columns are already calibrated by the device (µT), so a known
// synthetic hard iron, per-axis scale and soft iron is added to them; magcal
// calibrates the corrupted trial 02 against IGRF-14 with the optical reference
// attitude, and its heading on the corrupted trial 05 (a different recording) must
// be within 0.3° of the device's own calibration (the unmodified trial 05 readings)
// evaluated the same way: mean |ψ_mag − ψ_ref| over samples with |pitch| < 60°.
// Every 10th row is used (28.6 Hz instead of 285.7 Hz) to keep the test fast.
// The reference heading is relative to this IMU's own magnetic north plus IGRF's
// declination (PROVENANCE.md), so a constant heading offset is not measurable here.
#include "magcal/robust_fit.hpp"
#include "magcal/heading.hpp"
#include "magcal/reference_field.hpp"

#include "log_reader.hpp"
#include "test_support.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using namespace magcal;

namespace {

struct RealLog {
  std::vector<Sample<double>> samples;  ///< mag_raw_uT = the device-calibrated reading (µT)
  Eigen::Vector3d field_ned_uT{Eigen::Vector3d::Zero()};
};

/// Reads every `step`-th record of a BROAD CSV with the CLI's LogReader and puts
/// the IGRF-14 field (at the log's position and date, constant over the trial) in.
RealLog read_broad(const std::string& path, const ReferenceField& igrf, int step) {
  RealLog out;
  cli::LogOptions opts;
  cli::LogReader reader(path, opts, [](const std::string&, long, const std::string&) {});
  cli::LogRecord rec;
  long k = 0;
  while (reader.next(rec)) {
    if (k++ % step != 0) continue;
    if (out.samples.empty())
      out.field_ned_uT = igrf.evaluate(rec.decimal_year, rec.lat_deg, rec.lon_deg, rec.alt_m).ned_nT / 1000.0;
    Sample<double> s;
    s.time_s = rec.time_s;
    s.mag_raw_uT = rec.mag_uT;
    s.q_nb = rec.q_nb;
    s.field_ned_uT = out.field_ned_uT;
    s.has_reference_heading = rec.has_heading;
    out.samples.push_back(s);
  }
  return out;
}

/// The synthetic sensor error added on top of the device calibration:
/// raw' = diag(γ)·S·raw + b (scale γ, symmetric soft iron S, hard iron b in µT).
struct SyntheticError {
  Eigen::Matrix3d D;
  Eigen::Vector3d b_uT{25.0, -40.0, 12.0};
  SyntheticError() {
    Eigen::Matrix3d S;
    S << 1.0, 0.02, -0.015,  //
        0.02, 1.0, 0.01,     //
        -0.015, 0.01, 1.0;
    D = Eigen::Vector3d(1.08, 0.93, 1.03).asDiagonal() * S;
  }
  Eigen::Vector3d apply(const Eigen::Vector3d& m) const { return D * m + b_uT; }
};

struct HeadingStats {
  double mean_abs_deg{0};
  long n{0};
};

/// Mean |heading_error| (deg) over samples with |pitch| < 60° of the reference
/// attitude; `cal` applied to `mag` (the samples' own readings when mag is empty).
HeadingStats heading_stats(const RealLog& log, const Calibration<double>& cal, const std::vector<Eigen::Vector3d>& mag) {
  const double D = declination_of(log.field_ned_uT);
  HeadingStats st;
  double sum = 0;
  for (std::size_t i = 0; i < log.samples.size(); ++i) {
    const Sample<double>& s = log.samples[i];
    if (std::abs(rad_to_deg(euler_from_quaternion(s.q_nb).pitch_rad)) >= 60.0) continue;
    const Eigen::Vector3d h = cal.apply(mag.empty() ? s.mag_raw_uT : mag[i]);
    sum += std::abs(rad_to_deg(heading_error(h, s.q_nb, D)));
    ++st.n;
  }
  st.mean_abs_deg = st.n > 0 ? sum / double(st.n) : 0.0;
  return st;
}

}  // namespace

TEST_CASE("real BROAD data: calibration of a corrupted trial 02 matches the device calibration on trial 05",
          "[real][broad]") {
  MAGCAL_REQUIRE_SHARED();
  const std::filesystem::path dir = test::shared_dir() / "data/real/broad";
  const std::string f02 = (dir / "broad_02_undisturbed_slow_rotation_B.csv").string();
  const std::string f05 = (dir / "broad_05_undisturbed_slow_rotation_with_breaks_B.csv").string();
  REQUIRE(std::filesystem::exists(f02));
  REQUIRE(std::filesystem::exists(f05));
  const ReferenceField igrf = ReferenceField::load("igrf14", {(test::source_dir() / "data/magnetic").string()});
  const int step = 10;
  RealLog cal_log = read_broad(f02, igrf, step);
  const RealLog val_log = read_broad(f05, igrf, step);
  REQUIRE(cal_log.samples.size() > 4000);
  REQUIRE(val_log.samples.size() > 4000);

  const SyntheticError err;
  for (Sample<double>& s : cal_log.samples) s.mag_raw_uT = err.apply(s.mag_raw_uT);
  std::vector<Eigen::Vector3d> val_corrupted;
  for (const Sample<double>& s : val_log.samples) val_corrupted.push_back(err.apply(s.mag_raw_uT));

  // The device's own calibration: the unmodified readings, no further correction.
  const HeadingStats device = heading_stats(val_log, Calibration<double>::identity(), {});
  // The corrupted readings without calibration (how bad the injected error is).
  const HeadingStats corrupted = heading_stats(val_log, Calibration<double>::identity(), val_corrupted);
  REQUIRE(device.n > 1000);
  REQUIRE(device.n == corrupted.n);

  FitOptions<double> opt;
  opt.enforce_coverage = false;  // coverage is reported; trial 02's spans are printed below
  const FitResult<double> fit_auto = fit_calibration(cal_log.samples, opt);
  REQUIRE(fit_auto.ok());
  const HeadingStats ours = heading_stats(val_log, fit_auto.calibration, val_corrupted);

  std::string report;
  char line[320];
  std::snprintf(line, sizeof line,
                "BROAD every %dth row: fit on trial 02 (%zu samples; heading/pitch/roll span %.0f/%.0f/%.0f deg), "
                "evaluated on trial 05 (%ld samples with |pitch| < 60 deg)\n",
                step, cal_log.samples.size(), double(fit_auto.coverage.heading_span_deg),
                double(fit_auto.coverage.pitch_span_deg), double(fit_auto.coverage.roll_span_deg), device.n);
  report += line;
  std::snprintf(line, sizeof line, "mean |heading error|: device calibration %.3f deg; corrupted, uncalibrated %.3f deg\n",
                device.mean_abs_deg, corrupted.mean_abs_deg);
  report += line;
  std::snprintf(line, sizeof line, "magcal auto (chose %s): %.3f deg (difference to device %+.3f deg)\n",
                to_string(fit_auto.kind), ours.mean_abs_deg, ours.mean_abs_deg - device.mean_abs_deg);
  report += line;
  for (FitKind k : {FitKind::affine, FitKind::diagonal, FitKind::bias}) {
    FitOptions<double> o = opt;
    o.kind = k;
    const FitResult<double> f = fit_calibration(cal_log.samples, o);
    const HeadingStats h = heading_stats(val_log, f.calibration, val_corrupted);
    std::snprintf(line, sizeof line, "magcal %s: %.3f deg (difference to device %+.3f deg)%s\n", to_string(k),
                  h.mean_abs_deg, h.mean_abs_deg - device.mean_abs_deg, f.ok() ? "" : " [fit not ok]");
    report += line;
  }
  INFO(report);
  WARN(report);  // printed also when the test passes (numbers in docs/accuracy.md)

  CHECK(std::isfinite(ours.mean_abs_deg));
  CHECK(corrupted.mean_abs_deg > device.mean_abs_deg + 1.0);  // the injected error matters
  CHECK(std::abs(ours.mean_abs_deg - device.mean_abs_deg) <= 0.3);
}
