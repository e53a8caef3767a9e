// Example (b): batch-fit a log's samples with the model field from ReferenceField
// and write the params file that `magcal heading --params` and example (a) read.
//   example_batch_fit LOG.csv PARAMS.json
// Exit 0 if the calibration passes every check of calibrate() (coverage, fit,
// quality against the log's reference heading and the model field), 1 otherwise.
#include "sample_log.hpp"

#include <magcal/calibrate.hpp>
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
      s.mag_raw_uT = Eigen::Vector3d(r.mag_uT[0], r.mag_uT[1], r.mag_uT[2]);  // raw, body frame (µT)
      s.q_nb = Eigen::Quaterniond(r.q_wxyz[0], r.q_wxyz[1], r.q_wxyz[2], r.q_wxyz[3]);  // body → NED
      s.field_ned_uT = model.evaluate(r.decimal_year, r.lat_deg, r.lon_deg, r.alt_m).ned_uT();
      samples.push_back(s);
    }
    // The batch verdict in one call: the fit (automatic model, MAP with priors and
    // the local field), its coverage and every quality check, with the defaults of
    // `magcal calibrate` (limits from the error budget, reference heading σ 1°).
    const CalibrateConfig<double> config;
    const CalibrationVerdict<double> verdict = calibrate(samples, config);
    const FitResult<double>& fit = verdict.fit;
    if (!verdict.fit_usable()) return std::fprintf(stderr, "fit failed: %s\n", fit.reason.c_str()), 1;

    const LogRow& first = rows.front();
    const FieldValue f = model.evaluate(first.decimal_year, first.lat_deg, first.lon_deg, first.alt_m);
    const ReferenceFieldDoc field{model.name(), first.decimal_year, "", first.lat_deg, first.lon_deg,
                                  first.alt_m, f.ned_uT(), f.declination_deg, f.inclination_deg, f.total_uT()};
    const ParamsDoc doc = params_doc_of(verdict, field);  // the file `magcal calibrate` writes
    write_params(argv[2], doc);  // all or nothing
    std::printf("fit %s, %s (heading mean error %.2f deg, p95 %.2f deg), wrote %s\n", doc.fit.c_str(),
                doc.passed ? "passed" : "refused", verdict.stats.heading_mean_abs_deg, verdict.stats.heading_p95_deg, argv[2]);
    for (const QualityCheck& c : verdict.checks().checks)
      if (!c.passed) std::printf("  failed %s: %s\n", c.name.c_str(), c.message.c_str());
    return doc.passed ? 0 : 1;
  } catch (const ReferenceFieldError& e) {  // the model file is missing or the log is outside its range
    return std::fprintf(stderr, "model: %s\n", e.what()), 1;
  } catch (const ParamsError& e) {
    return std::fprintf(stderr, "%s\n", e.located().c_str()), 1;
  }
}
