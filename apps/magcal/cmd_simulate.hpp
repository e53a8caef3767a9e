#pragma once
// `magcal simulate`: writes a simulated walk (library: magcal/simulate.hpp) as a
// magcal log CSV plus a truth JSON (sensor errors and the calibration that
// inverts them), for tests, benchmarks and the sample logs.
#include "cli_fwd.hpp"
#include "model_options.hpp"

#include <magcal/simulate.hpp>

#include <optional>
#include <string>
#include <vector>

namespace magcal::cli {

struct SimulateOptions {
  std::string scenario{"dangling"};
  std::uint64_t seed{1};
  // Trajectory (unset: the scenario's default_trajectory()).
  std::optional<double> duration_s, rate_hz, heading_turn_deg, swing_deg, step_hz,
      initial_heading_deg, heading_wobble_deg, pocket_pitch_deg;
  std::optional<int> loops;
  // Sensor.
  std::optional<double> noise_uT;
  bool no_soft_iron{false};
  bool ideal_sensor{false};
  // Reference errors.
  double heading_noise_deg{1.0};
  double heading_bias_deg{0.0};
  double heading_drift_deg_per_s{0.0};
  double attitude_noise_deg{0.5};
  // Disturbances "START_S,DURATION_S,X,Y,Z[,ned|body]" (DURATION_S "inf": persistent).
  std::vector<std::string> disturbances;
  // Location and date written into the log (and used for the model field).
  double lat_deg{51.08};
  double lon_deg{-114.13};
  double alt_m{1100.0};
  std::string date{"2026-06-01"};
  /// The model the earth field comes from (--model, --model-dir, --allow-extrapolation).
  ModelOptions model;
  /// The earth field [N, E, D] (µT) instead of the model, e.g. "16.3,0,52.6".
  std::string field_ned_uT;
  /// Which attitude columns the CSV carries: "both" (Euler + quaternion),
  /// "euler" (heading/pitch/roll only) or "quaternion" (qw..qz only).
  std::string attitude_columns{"both"};
  std::string output;
  std::string truth;
};

/// A disturbance from its command-line form
/// "START_S,DURATION_S,X_uT,Y_uT,Z_uT[,ned|body]" (frame default ned; DURATION_S
/// "inf" makes it persistent).
/// @throws CliError(exit_usage, ...) naming the offending field.
Disturbance parse_disturbance(const std::string& text);

/// The simulator configuration the options describe.
/// @throws CliError(exit_usage, ...) for an unknown scenario or bad disturbance.
SimConfig make_sim_config(const SimulateOptions& options);

/// The log CSV text: header `time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,
/// roll_deg,lat_deg,lon_deg,alt_m,decimal_year,qw,qx,qy,qz`, one row per sample;
/// mag = raw reading (µT, body, %.6f); heading/pitch/roll = ZYX Euler angles of
/// the reference attitude (deg, heading in [0, 360), %.6f); q = the reference
/// attitude body → NED (%.9f, qw ≥ 0). @p euler / @p quaternion select the
/// attitude columns (at least one should be true).
std::string sim_log_csv(const SimLog& log, double lat_deg, double lon_deg, double alt_m,
                        double decimal_year, bool euler = true, bool quaternion = true);

/// Registers the `simulate` subcommand.
void setup_simulate(CLI::App& app);

/// Runs it: takes the earth field from the model at (lat, lon, alt, date), or
/// from --field-ned-uT; simulates; writes the CSV and the truth JSON atomically.
/// @throws CliError(exit_model) if the model is missing or the point outside its
///   validity (unless --allow-extrapolation), CliError(exit_usage) for bad
///   options, CliError(exit_io) if an output cannot be written.
void run_simulate(const SimulateOptions& options);

}  // namespace magcal::cli
