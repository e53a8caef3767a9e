#pragma once
// The coverage thresholds (include/magcal/coverage.hpp) and the quality limits
// (include/magcal/quality.hpp QualityLimits) as options of the
// commands that judge a calibration: `magcal calibrate` (its fit) and `magcal
// monitor` (the online calibrator's candidates), with one name and help text each,
// and the option names that the checks' remedy texts give (QualitySetting).
#include "cli_fwd.hpp"

#include <magcal/coverage.hpp>
#include <magcal/quality.hpp>

namespace magcal::cli {

/// Adds --min-heading-span, --min-pitch-span, --min-roll-span and --min-samples to
/// `sub`, bound to `coverage` (the paper's spans; defaults shown in the help).
void add_coverage_options(CLI::App* sub, CoverageThresholds<double>& coverage);

/// Adds --max-heading-sigma, --calibration-heading-error, --min-scale, --max-scale,
/// --max-bias, --max-heading-mean, --max-heading-p95, --max-intensity-diff,
/// --max-inclination-diff, --max-horizontal-diff, --max-vertical-diff and
/// --max-residual-rms to `sub`, bound to `limits` (defaults shown in the help).
/// --reference-heading-sigma is each command's own (the monitor's feeds its monitor too).
void add_quality_limit_options(CLI::App* sub, QualityLimits<double>& limits);

/// The `magcal calibrate` option that changes a setting a remedy names.
const char* calibrate_option_name(QualitySetting s);

/// The `magcal monitor` option that changes a setting a remedy names: the coverage
/// thresholds, the quality limits and --reference-heading-sigma; nullptr (the
/// library's name) for the fit kind and the local-field allowance, which the
/// monitor does not expose.
const char* monitor_option_name(QualitySetting s);

}  // namespace magcal::cli
