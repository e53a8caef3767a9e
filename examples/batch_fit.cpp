// Example (b): batch-fit a log's samples with the model field from ReferenceField
// and write the params file that `magcal heading --params` and example (a) read.
//   example_batch_fit LOG.csv PARAMS.json
// Exit 0 if the fit is ok and the calibrated heading of the log agrees with its
// reference heading (RMS within the budget below), 1 otherwise.
#include "sample_log.hpp"

#include <magcal/calibration_fit.hpp>
#include <magcal/heading.hpp>
#include <magcal/params_json.hpp>      // component magcal::json
#include <magcal/reference_field.hpp>
#include <magcal/version.hpp>          // MAGCAL_MODEL_DIR: the installed models

#include <cmath>
#include <cstdio>

int main(int argc, char** argv) {
  using namespace magcal;
  if (argc != 3) return std::fprintf(stderr, "usage: example_batch_fit LOG.csv PARAMS.json\n"), 2;
  try {
    const ReferenceField model = ReferenceField::load("wmm2025", {MAGCAL_MODEL_DIR});
    const std::vector<LogRow> rows = read_log(argv[1]);
    if (rows.empty()) return std::fprintf(stderr, "%s: no readable rows\n", argv[1]), 1;
    std::vector<Sample<double>> samples;
    for (const LogRow& r : rows) {
      Sample<double> s;
      s.time_s = r.time_s;
      s.mag_raw = Eigen::Vector3d(r.mag_uT[0], r.mag_uT[1], r.mag_uT[2]);  // raw, body frame (µT)
      s.q_nb = Eigen::Quaterniond(r.q_wxyz[0], r.q_wxyz[1], r.q_wxyz[2], r.q_wxyz[3]);  // body → NED
      s.field_ned = model.evaluate(r.decimal_year, r.lat_deg, r.lon_deg, r.alt_m).ned_nT / 1000.0;  // nT → µT
      samples.push_back(s);
    }
    const FitResult<double> fit = fit_calibration(samples, FitOptions<double>{});  // automatic model choice
    if (!fit.ok()) return std::fprintf(stderr, "fit failed: %s\n", fit.reason.c_str()), 1;

    // The check: calibrated heading against the log's reference heading. Budget
    // for the sample log (data/samples/README.md), RMS: reference heading noise
    // 1°; sensor noise 0.3 µT over H = 16.3 µT → 1.05°; reference pitch/roll
    // noise 0.5° × tan(inclination 72.8°) → 1.6°; the calibration's own 0.7°
    // (fit.predicted_heading_sigma_deg): √(1 + 1.1 + 2.6 + 0.5) ≈ 2.3°. Limit 3°
    // (measured 2.15°); the raw readings give 55°.
    double sum2 = 0;
    for (const Sample<double>& s : samples) {
      const double e = heading_error(fit.calibration.apply(s.mag_raw), s.q_nb, declination_of(s.field_ned));
      sum2 += e * e;
    }
    const double rms_deg = rad_to_deg(std::sqrt(sum2 / static_cast<double>(samples.size())));
    const double limit_deg = 3.0;

    ParamsDoc doc;  // the file `magcal calibrate` writes (here: calibration, field, coverage, one check)
    set_calibration(doc, fit.calibration);
    doc.residual_rms_uT = fit.residual_rms_uT;
    if (fit.has_covariance) doc.heading_std_deg = fit.predicted_heading_sigma_deg;
    const LogRow& first = rows.front();
    const FieldValue f = model.evaluate(first.decimal_year, first.lat_deg, first.lon_deg, first.alt_m);
    doc.reference_field = ReferenceFieldDoc{model.name(), first.decimal_year, "", first.lat_deg, first.lon_deg,
                                            first.alt_m, f.ned_nT / 1000.0, f.declination_deg, f.inclination_deg,
                                            f.total_nT / 1000.0};
    doc.coverage = CoverageDoc{fit.coverage.heading_span_deg, fit.coverage.pitch_span_deg,
                               fit.coverage.roll_span_deg, fit.coverage.n_samples};
    doc.passed = rms_deg <= limit_deg;  // `magcal calibrate` runs every check of quality.hpp instead
    doc.checks.push_back(CheckDoc{"heading_rms", rms_deg, limit_deg, doc.passed, doc.passed ? "ok" : "check_failed",
                                  "RMS heading error against the reference (deg)"});
    doc.auto_reason = fit.auto_reason;
    write_params(argv[2], doc);  // all or nothing
    std::printf("fit %s, heading RMS error %.2f deg (limit %.1f), wrote %s\n", doc.fit.c_str(), rms_deg, limit_deg,
                argv[2]);
    return doc.passed ? 0 : 1;
  } catch (const ReferenceFieldError& e) {  // the model file is missing or the log is outside its range
    return std::fprintf(stderr, "model: %s\n", e.what()), 1;
  } catch (const ParamsError& e) {
    return std::fprintf(stderr, "%s\n", e.located().c_str()), 1;
  }
}
