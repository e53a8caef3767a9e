#include "cmd_simulate.hpp"

#include "atomic_output.hpp"
#include "errors.hpp"
#include "text.hpp"

#include <CLI/CLI.hpp>

#include <magcal/date.hpp>
#include <magcal/heading.hpp>
#include <magcal/version.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <system_error>

namespace magcal::cli {

namespace {

/// Splits on commas (no trimming beyond surrounding spaces).
std::vector<std::string> split_commas(const std::string& text) {
  std::vector<std::string> parts;
  std::string cur;
  for (char ch : text) {
    if (ch == ',') { parts.push_back(cur); cur.clear(); }
    else cur += ch;
  }
  parts.push_back(cur);
  for (std::string& p : parts) {
    const auto b = p.find_first_not_of(" \t");
    const auto e = p.find_last_not_of(" \t");
    p = b == std::string::npos ? std::string() : p.substr(b, e - b + 1);
  }
  return parts;
}

/// Locale-independent finite number, or throws CliError(exit_usage) naming `what`.
double parse_number(const std::string& text, const std::string& what) {
  double v = 0;
  if (!parse_finite(text, v))
    throw CliError(exit_usage, what + ": expected a finite number, got '" + text + "'");
  return v;
}

Eigen::Vector3d parse_vector3(const std::string& text, const std::string& what) {
  const std::vector<std::string> parts = split_commas(text);
  if (parts.size() != 3) throw CliError(exit_usage, what + ": expected three comma-separated numbers N,E,D, got '" + text + "'");
  return Eigen::Vector3d(parse_number(parts[0], what), parse_number(parts[1], what),
                         parse_number(parts[2], what));
}

/// printf-style append (the CLI never calls setlocale, so the decimal point is '.').
void appendf(std::string& out, const char* fmt, double v) {
  char buf[64];
  const int n = std::snprintf(buf, sizeof buf, fmt, v == 0.0 ? 0.0 : v);  // no "-0.000000"
  out.append(buf, static_cast<std::size_t>(n));
}

nlohmann::ordered_json vec_json(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
nlohmann::ordered_json mat_json(const Eigen::Matrix3d& m) {
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (int i = 0; i < 3; ++i) rows.push_back({m(i, 0), m(i, 1), m(i, 2)});
  return rows;
}

/// Where the earth field came from (for the truth file).
struct FieldSource {
  std::string model;  ///< model name, or "fixed" for --field-ned-uT
  double decimal_year{0};
  Eigen::Vector3d field_ned_uT{Eigen::Vector3d::Zero()};
};

std::string truth_json(const SimLog& log, const SimulateOptions& o, const FieldSource& src) {
  using json = nlohmann::ordered_json;
  const Calibration<double> cal = log.truth_calibration();
  const TrajectoryConfig& t = log.config.trajectory;
  json j;
  j["format"] = "magcal-simulation-truth";
  j["format_version"] = 1;
  j["magcal_version"] = MAGCAL_VERSION;
  j["seed"] = log.seed;
  j["model_equation"] = "raw_uT = D * (field_body_uT + disturbance_body_uT) + bias_uT + noise, "
                        "D = diag(scale) * misalignment * soft_iron";
  j["sensor"] = {{"bias_uT", vec_json(log.sensor.hard_iron_uT)},
                 {"scale", vec_json(log.sensor.scale)},
                 {"soft_iron", mat_json(log.sensor.soft_iron)},
                 {"misalignment", mat_json(log.sensor.misalignment)},
                 {"distortion", mat_json(log.sensor.distortion())},
                 {"noise_uT", log.sensor.noise_uT}};
  // Same keys as magcal's params file: calibrated = soft_iron · (raw − bias).
  json c = {{"format_version", 1}, {"fit", to_string(cal.fit)}, {"unit", "uT"},
            {"bias_uT", vec_json(cal.bias_uT)}, {"soft_iron", mat_json(cal.soft_iron)}};
  if (cal.fit == FitKind::diagonal || cal.fit == FitKind::bias) c["scale"] = vec_json(cal.scale());
  j["calibration"] = c;
  const Eigen::Vector3d& f = src.field_ned_uT;
  j["reference_field"] = {{"model", src.model},
                          {"decimal_year", src.decimal_year},
                          {"date", o.date},
                          {"lat_deg", o.lat_deg},
                          {"lon_deg", o.lon_deg},
                          {"alt_m", o.alt_m},
                          {"field_ned_uT", vec_json(f)},
                          {"declination_deg", rad_to_deg(declination_of(f))},
                          {"inclination_deg", rad_to_deg(inclination_of(f))},
                          {"total_uT", f.norm()}};
  j["trajectory"] = {{"scenario", to_string(t.scenario)},
                     {"duration_s", t.duration_s},
                     {"rate_hz", t.rate_hz},
                     {"samples", log.samples.size()},
                     {"heading_turn_deg", t.heading_turn_deg},
                     {"swing_deg", t.swing_deg},
                     {"step_hz", t.step_hz},
                     {"initial_heading_deg", t.initial_heading_deg},
                     {"heading_wobble_deg", t.heading_wobble_deg},
                     {"turn_duration_s", t.turn_duration_s},
                     {"pocket_pitch_deg", t.pocket_pitch_deg},
                     {"loops", t.loops}};
  const ReferenceErrors& r = log.config.reference;
  j["reference_errors"] = {{"heading_noise_deg", r.heading_noise_deg},
                           {"heading_bias_deg", r.heading_bias_deg},
                           {"heading_drift_deg_per_s", r.heading_drift_deg_per_s},
                           {"attitude_noise_deg", r.attitude_noise_deg}};
  const SensorErrorRanges& g = log.config.ranges;
  j["sensor_ranges"] = {{"drawn", !log.config.sensor.has_value()},
                        {"hard_iron_min_uT", g.hard_iron_min_uT},
                        {"hard_iron_max_uT", g.hard_iron_max_uT},
                        {"scale_min", g.scale_min},
                        {"scale_max", g.scale_max},
                        {"soft_iron_offdiag_max", g.soft_iron_offdiag_max},
                        {"non_orthogonality_max_deg", g.non_orthogonality_max_deg},
                        {"soft_iron", g.soft_iron}};
  json dist = json::array();
  for (const Disturbance& d : log.config.disturbances)
    dist.push_back({{"t_start_s", d.t_start_s},
                    {"duration_s", d.persistent ? json(nullptr) : json(d.duration_s)},
                    {"persistent", d.persistent},
                    {"frame", d.in_body_frame ? "body" : "ned"},
                    {"field_uT", vec_json(d.field_uT)}});
  j["disturbances"] = dist;
  return j.dump(2) + "\n";
}

}  // namespace

Disturbance parse_disturbance(const std::string& text) {
  const std::string what = "--disturbance '" + text + "'";
  const std::vector<std::string> p = split_commas(text);
  if (p.size() != 5 && p.size() != 6)
    throw CliError(exit_usage, what + ": expected START_S,DURATION_S,X_uT,Y_uT,Z_uT[,ned|body]");
  Disturbance d;
  d.t_start_s = parse_number(p[0], what + " START_S");
  if (p[1] == "inf") {
    d.persistent = true;
  } else {
    d.duration_s = parse_number(p[1], what + " DURATION_S");
    if (d.duration_s <= 0) throw CliError(exit_usage, what + ": DURATION_S must be > 0 (or 'inf')");
  }
  d.field_uT = Eigen::Vector3d(parse_number(p[2], what + " X_uT"), parse_number(p[3], what + " Y_uT"),
                               parse_number(p[4], what + " Z_uT"));
  if (p.size() == 6) {
    if (p[5] == "body") d.in_body_frame = true;
    else if (p[5] != "ned") throw CliError(exit_usage, what + ": frame must be 'ned' or 'body', got '" + p[5] + "'");
  }
  return d;
}

SimConfig make_sim_config(const SimulateOptions& o) {
  Scenario s{};
  if (!parse_scenario(o.scenario.c_str(), s))
    throw CliError(exit_usage, "unknown scenario '" + o.scenario +
                                   "' (valid: handheld, dangling, pocket, tumble, validation)");
  SimConfig c;
  c.trajectory = default_trajectory(s);
  TrajectoryConfig& t = c.trajectory;
  if (o.duration_s) t.duration_s = *o.duration_s;
  if (o.rate_hz) t.rate_hz = *o.rate_hz;
  if (o.heading_turn_deg) t.heading_turn_deg = *o.heading_turn_deg;
  if (o.swing_deg) t.swing_deg = *o.swing_deg;
  if (o.step_hz) t.step_hz = *o.step_hz;
  if (o.initial_heading_deg) t.initial_heading_deg = *o.initial_heading_deg;
  if (o.heading_wobble_deg) t.heading_wobble_deg = *o.heading_wobble_deg;
  if (o.pocket_pitch_deg) t.pocket_pitch_deg = *o.pocket_pitch_deg;
  if (o.loops) t.loops = *o.loops;
  c.ranges.soft_iron = !o.no_soft_iron;
  if (o.noise_uT) c.ranges.noise_uT = *o.noise_uT;
  if (o.ideal_sensor) {
    SensorErrors ideal = SensorErrors::ideal();
    ideal.noise_uT = c.ranges.noise_uT;
    c.sensor = ideal;
  }
  c.reference = ReferenceErrors{o.heading_noise_deg, o.heading_bias_deg, o.heading_drift_deg_per_s,
                                o.attitude_noise_deg};
  for (const std::string& d : o.disturbances) c.disturbances.push_back(parse_disturbance(d));
  return c;
}

std::string sim_log_csv(const SimLog& log, double lat_deg, double lon_deg, double alt_m,
                        double decimal_year, bool euler, bool quaternion) {
  std::string out = std::string("time_s,mag_x,mag_y,mag_z") + (euler ? ",heading_deg,pitch_deg,roll_deg" : "") +
                    ",lat_deg,lon_deg,alt_m,decimal_year" + (quaternion ? ",qw,qx,qy,qz" : "") + "\n";
  out.reserve(out.size() + log.samples.size() * 160);
  std::string fixed;  // the per-log constant columns
  appendf(fixed, ",%.9f", lat_deg);
  appendf(fixed, ",%.9f", lon_deg);
  appendf(fixed, ",%.3f", alt_m);
  appendf(fixed, ",%.9f", decimal_year);
  for (const SimSample& s : log.samples) {
    Eigen::Quaterniond q = s.q_ref.normalized();
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    const EulerAngles<double> e = euler_from_quaternion(q);
    double heading = wrap_360_deg(rad_to_deg(e.heading_rad));
    if (heading >= 359.9999995) heading = 0.0;  // would print as 360.000000
    appendf(out, "%.6f", s.time_s);
    for (int i = 0; i < 3; ++i) appendf(out, ",%.6f", s.mag_raw_uT(i));
    if (euler) {
      appendf(out, ",%.6f", heading);
      appendf(out, ",%.6f", rad_to_deg(e.pitch_rad));
      appendf(out, ",%.6f", rad_to_deg(e.roll_rad));
    }
    out += fixed;
    if (quaternion) {
      appendf(out, ",%.9f", q.w());
      appendf(out, ",%.9f", q.x());
      appendf(out, ",%.9f", q.y());
      appendf(out, ",%.9f", q.z());
    }
    out += '\n';
  }
  return out;
}

void setup_simulate(CLI::App& app) {
  auto opt = std::make_shared<SimulateOptions>();
  CLI::App* sub = app.add_subcommand(
      "simulate",
      "Simulate a walk (or tumble) with a distorted magnetometer and a noisy reference attitude;\n"
      "write a magcal log CSV and the truth (sensor errors, inverting calibration) as JSON.");
  sub->add_option("--scenario", opt->scenario, "motion: handheld, dangling, pocket, tumble, validation")
      ->check(CLI::IsMember({"handheld", "dangling", "pocket", "tumble", "validation"}))
      ->capture_default_str();
  sub->add_option("--seed", opt->seed, "random seed (same seed, same output)")->capture_default_str();
  sub->add_option("--duration-s", opt->duration_s, "log length (s; default per scenario)")
      ->check(CLI::Range(1e-3, 1e6));
  sub->add_option("--rate-hz", opt->rate_hz, "sample rate (Hz; default 50)")->check(CLI::Range(1e-3, 1e5));
  sub->add_option("--heading-turn-deg", opt->heading_turn_deg,
                  "heading turn (deg): dangling/pocket one turn, handheld each corner")
      ->check(CLI::Range(-720.0, 720.0));
  sub->add_option("--swing-deg", opt->swing_deg,
                  "pitch/roll change, peak to peak (deg; handheld: tilt of the tilted loops)")
      ->check(CLI::Range(0.0, 180.0));
  sub->add_option("--step-hz", opt->step_hz, "walking step frequency (Hz; default 1.8)")->check(CLI::Range(0.0, 10.0));
  sub->add_option("--initial-heading-deg", opt->initial_heading_deg, "heading at t = 0 (deg)");
  sub->add_option("--heading-wobble-deg", opt->heading_wobble_deg, "heading sway at the step frequency (deg)")
      ->check(CLI::Range(0.0, 45.0));
  sub->add_option("--pocket-pitch-deg", opt->pocket_pitch_deg, "pocket: mean pitch (deg; default 80)")
      ->check(CLI::Range(-180.0, 180.0));
  sub->add_option("--loops", opt->loops, "handheld: number of loops (default 4)")->check(CLI::Range(1, 1000));
  sub->add_option("--noise-uT", opt->noise_uT, "magnetometer white noise sigma (uT; default 0.3)")
      ->check(CLI::Range(0.0, 100.0));
  sub->add_flag("--no-soft-iron", opt->no_soft_iron,
                "no soft iron or non-orthogonality (the paper's diagonal model holds exactly)");
  sub->add_flag("--ideal-sensor", opt->ideal_sensor, "no hard iron, scale or soft iron (noise only)");
  sub->add_option("--heading-noise-deg", opt->heading_noise_deg, "reference heading noise sigma (deg)")
      ->check(CLI::Range(0.0, 90.0))->capture_default_str();
  sub->add_option("--heading-bias-deg", opt->heading_bias_deg, "reference heading bias (deg)")
      ->check(CLI::Range(-180.0, 180.0))->capture_default_str();
  sub->add_option("--heading-drift-deg-per-s", opt->heading_drift_deg_per_s, "reference heading bias drift (deg/s)")
      ->check(CLI::Range(-10.0, 10.0))->capture_default_str();
  sub->add_option("--attitude-noise-deg", opt->attitude_noise_deg, "reference pitch/roll noise sigma (deg)")
      ->check(CLI::Range(0.0, 90.0))->capture_default_str();
  sub->add_option("--disturbance", opt->disturbances,
                  "extra field START_S,DURATION_S,X_uT,Y_uT,Z_uT[,ned|body] (DURATION_S 'inf' = "
                  "persistent; repeatable)");
  sub->add_option("--lat", opt->lat_deg, "latitude (deg, WGS84)")->check(CLI::Range(-90.0, 90.0))->capture_default_str();
  sub->add_option("--lon", opt->lon_deg, "longitude (deg, east positive)")->check(CLI::Range(-360.0, 360.0))->capture_default_str();
  sub->add_option("--alt", opt->alt_m, "height above the WGS84 ellipsoid (m)")->check(CLI::Range(-1e4, 1e6))->capture_default_str();
  sub->add_option("--date", opt->date, "date, ISO YYYY-MM-DD[THH:MM[:SS]]")->capture_default_str();
  add_model_options(*sub, opt->model);
  sub->add_option("--field-ned-uT", opt->field_ned_uT, "earth field N,E,D (uT) instead of the model");
  sub->add_option("--attitude-columns", opt->attitude_columns,
                  "attitude columns in the CSV: both (Euler + quaternion), euler, quaternion")
      ->check(CLI::IsMember({"both", "euler", "quaternion"}))
      ->capture_default_str();
  sub->add_option("-o,--output", opt->output, "log CSV to write")->required();
  sub->add_option("--truth", opt->truth, "truth JSON to write");
  sub->callback([opt]() { run_simulate(*opt); });
}

void run_simulate(const SimulateOptions& o) {
  double decimal_year = 0;
  if (!parse_iso_date(o.date.c_str(), o.date.size(), decimal_year))
    throw CliError(exit_usage, "--date: expected YYYY-MM-DD[THH:MM[:SS]], got '" + o.date + "'");
  const SimConfig config = make_sim_config(o);
  FieldSource src;
  src.decimal_year = decimal_year;
  if (!o.field_ned_uT.empty()) {
    src.model = "fixed";
    src.field_ned_uT = parse_vector3(o.field_ned_uT, "--field-ned-uT");
  } else {
    const ReferenceField model = resolve_model(o.model, decimal_year, "the date", nullptr);  // auto: by date
    if (check_validity(model, o.model, decimal_year, o.alt_m))
      std::cerr << "magcal: warning: " << validity_problem(model, decimal_year, o.alt_m) << "\n";
    try {
      src.field_ned_uT = model.evaluate(decimal_year, o.lat_deg, o.lon_deg, o.alt_m).ned_uT();
    } catch (const ReferenceFieldError& e) {
      throw CliError(exit_model, e.what());
    }
    src.model = model.name();
  }
  const SimLog log = simulate(config, src.field_ned_uT, o.seed);
  if (log.status != Status::ok) throw CliError(exit_usage, std::string("cannot simulate: ") + log.reason);
  // Build both outputs first so that a failure leaves neither half-written.
  const std::string csv = sim_log_csv(log, o.lat_deg, o.lon_deg, o.alt_m, decimal_year,
                                      o.attitude_columns != "quaternion", o.attitude_columns != "euler");
  const std::string truth = o.truth.empty() ? std::string() : truth_json(log, o, src);
  // Both temporary files exist before either is renamed into place.
  AtomicOutputFile csv_file(o.output);
  std::optional<AtomicOutputFile> truth_file;
  if (!o.truth.empty()) truth_file.emplace(o.truth);
  csv_file.write(csv);
  if (truth_file) truth_file->write(truth);
  csv_file.commit();
  if (truth_file) truth_file->commit();
}

}  // namespace magcal::cli
