#include "quality_options.hpp"

#include <CLI/CLI.hpp>

namespace magcal::cli {

void add_coverage_options(CLI::App* sub, CoverageThresholds<double>& coverage) {
  sub->add_option("--min-heading-span", coverage.min_heading_span_deg, "coverage: smallest heading span (deg)")
      ->check(CLI::Range(0.0, 360.0))->capture_default_str();
  sub->add_option("--min-pitch-span", coverage.min_pitch_span_deg, "coverage: smallest pitch span (deg)")
      ->check(CLI::Range(0.0, 180.0))->capture_default_str();
  sub->add_option("--min-roll-span", coverage.min_roll_span_deg, "coverage: smallest roll span (deg)")
      ->check(CLI::Range(0.0, 360.0))->capture_default_str();
  sub->add_option("--min-samples", coverage.min_samples, "coverage: fewest samples")
      ->check(CLI::Range(1L, 1000000000L))->capture_default_str();
}

void add_quality_limit_options(CLI::App* sub, QualityLimits<double>& limits) {
  sub->add_option("--max-heading-sigma", limits.max_heading_sigma_deg,
                  "largest predicted heading uncertainty of the calibration (deg, 1 sigma) at tilts up to 20 deg; "
                  "also what accepts a pitch or roll span below the paper's 20 deg (and calibrate's "
                  "--coverage-by-uncertainty)")
      ->check(CLI::Range(0.0, 180.0))->capture_default_str();
  sub->add_option("--calibration-heading-error", limits.calibration_heading_error_deg,
                  "heading error (deg) a calibration may add to the per-sample noise in the heading-error limits "
                  "derived from the error budget")
      ->check(CLI::Range(0.0, 180.0))->capture_default_str();
  sub->add_option("--min-scale", limits.min_scale, "quality: smallest scale factor")
      ->check(CLI::Range(0.0, 1e6))->capture_default_str();
  sub->add_option("--max-scale", limits.max_scale, "quality: largest scale factor")
      ->check(CLI::Range(0.0, 1e6))->capture_default_str();
  sub->add_option("--max-bias", limits.max_bias_uT,
                  "quality: largest |bias| (uT); default: half the range of the widest phone magnetometers")
      ->check(CLI::Range(0.0, 1e9))->capture_default_str();
  sub->add_option("--max-heading-mean", limits.max_heading_mean_deg,
                  "quality: largest mean |heading error| (deg); 0: from the error budget (reference sigma, "
                  "field noise over H, --calibration-heading-error)")
      ->check(CLI::Range(0.0, 180.0))->capture_default_str();
  sub->add_option("--max-heading-p95", limits.max_heading_p95_deg,
                  "quality: largest p95 |heading error| (deg); 0: from the error budget")
      ->check(CLI::Range(0.0, 180.0))->capture_default_str();
  sub->add_option("--max-intensity-diff", limits.max_intensity_diff_uT,
                  "quality: largest |mean(|h| - F)| (uT)")
      ->check(CLI::Range(0.0, 1e9))->capture_default_str();
  sub->add_option("--max-inclination-diff", limits.max_inclination_diff_deg,
                  "quality: largest |mean inclination difference| (deg)")
      ->check(CLI::Range(0.0, 180.0))->capture_default_str();
  sub->add_option("--max-horizontal-diff", limits.max_horizontal_diff_uT,
                  "quality: largest RMS north/east difference (uT)")
      ->check(CLI::Range(0.0, 1e9))->capture_default_str();
  sub->add_option("--max-vertical-diff", limits.max_vertical_diff_uT, "quality: largest RMS down difference (uT)")
      ->check(CLI::Range(0.0, 1e9))->capture_default_str();
  sub->add_option("--max-residual-rms", limits.max_residual_rms_uT, "quality: largest fit residual RMS (uT)")
      ->check(CLI::Range(0.0, 1e9))->capture_default_str();
}

const char* calibrate_option_name(QualitySetting s) {
  switch (s) {
    case QualitySetting::min_samples: return "--min-samples";
    case QualitySetting::min_heading_span: return "--min-heading-span";
    case QualitySetting::min_pitch_span: return "--min-pitch-span";
    case QualitySetting::min_roll_span: return "--min-roll-span";
    case QualitySetting::fit_kind: return "--fit";
    case QualitySetting::max_heading_sigma: return "--max-heading-sigma";
    case QualitySetting::min_scale: return "--min-scale";
    case QualitySetting::max_scale: return "--max-scale";
    case QualitySetting::max_bias: return "--max-bias";
    case QualitySetting::reference_heading_sigma: return "--reference-heading-sigma";
    case QualitySetting::max_heading_mean: return "--max-heading-mean";
    case QualitySetting::max_heading_p95: return "--max-heading-p95";
    case QualitySetting::max_intensity_diff: return "--max-intensity-diff";
    case QualitySetting::max_inclination_diff: return "--max-inclination-diff";
    case QualitySetting::local_field_sigma: return "--local-field-sigma";
    case QualitySetting::max_horizontal_diff: return "--max-horizontal-diff";
    case QualitySetting::max_vertical_diff: return "--max-vertical-diff";
    case QualitySetting::max_residual_rms: return "--max-residual-rms";
  }
  return nullptr;
}

const char* monitor_option_name(QualitySetting s) {
  switch (s) {
    case QualitySetting::fit_kind:
    case QualitySetting::local_field_sigma: return nullptr;
    default: return calibrate_option_name(s);
  }
}

}  // namespace magcal::cli
