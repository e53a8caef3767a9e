#pragma once
// The --plot figures of `magcal heading` and `magcal calibrate` (SVG, svg_plot.hpp).
// Each makes its own pass over the log (without printing the reader's warnings
// again) — or, for calibrate, over samples the caller already has (its
// SampleSpool) — decimating every series per pixel column, so memory does not
// grow with the log and the commands that call them need one call, not a change
// in their own loops. Nothing here writes a file: the caller writes the returned
// text atomically together with its other outputs.
#include "log_options.hpp"
#include "model_options.hpp"

#include <magcal/calibration.hpp>
#include <magcal/coverage.hpp>
#include <magcal/reference_field.hpp>
#include <magcal/sample.hpp>

#include <functional>

#include <string>

namespace magcal::cli {

/// Figure for `magcal heading --plot`: panel 1 the reference, raw and calibrated
/// headings (deg, [0, 360), dots: they wrap) over time (s); panel 2 the errors
/// calibrated − reference and raw − reference (deg, wrapped to (−180, 180]).
/// Headings and errors are those of the trace CSV (heading_from_field /
/// heading_error with the row's q_nb and model declination); rows without a
/// reference heading appear only as raw/calibrated headings from the tilt.
/// @param title figure title; the log path is the subtitle.
/// @throws InputError / CliError(exit_model) exactly as LogSampleReader.
std::string render_heading_plot(const std::string& log_path, const LogOptions& log, const ReferenceField& model,
                                const ModelOptions& model_opts, const Calibration<double>& cal,
                                const std::string& title);

/// Figure for `magcal calibrate --plot`: attitude coverage (reference heading,
/// pitch and roll over time, deg, with the spans found and required written in
/// the panel notes and the pitch/roll ranges shaded), residuals per body axis
/// (calibrated − model field in the body frame, µT), total intensity |h_cal| vs
/// the model |h| (µT) and inclination of the calibrated field (rotated into NED
/// with q_nb) vs the model inclination (deg), all over time (s).
/// @param coverage the coverage the fit found (spans); @param required the thresholds.
/// @param subtitle e.g. "fit diagonal: passed" (the log path is added).
/// @throws InputError / CliError(exit_model) exactly as LogSampleReader.
std::string render_calibration_plot(const std::string& log_path, const LogOptions& log, const ReferenceField& model,
                                    const ModelOptions& model_opts, const Calibration<double>& cal,
                                    const CoverageReport<double>& coverage,
                                    const CoverageThresholds<double>& required, const std::string& subtitle);

/// The same figure from samples already paired with the model field (e.g. the
/// SampleSpool of calibrate's first pass): `next` fills the next sample of the log
/// in order and returns false at the end; the figure is identical to the one of
/// the overload above for the same samples.
/// @throws whatever `next` throws.
std::string render_calibration_plot(const std::string& log_path, const std::function<bool(Sample<double>&)>& next,
                                    const Calibration<double>& cal, const CoverageReport<double>& coverage,
                                    const CoverageThresholds<double>& required, const std::string& subtitle);

}  // namespace magcal::cli
