#include "plot_reports.hpp"

#include "log_samples.hpp"
#include "svg_plot.hpp"

#include <magcal/frames.hpp>
#include <magcal/heading.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace magcal::cli {

namespace {

constexpr int figure_width_px = 1000;
const char* const c_ref = "#222222";
const char* const c_raw = "#ff7f0e";
const char* const c_cal = "#1f77b4";
const char* const c_model = "#d62728";
const char* const c_axis[3] = {"#1f77b4", "#2ca02c", "#9467bd"};

/// Decimation buckets: one per 2 pixel columns (each keeps up to 4 points).
std::size_t columns() { return static_cast<std::size_t>(plot_area_width(figure_width_px) / 2); }

Series series(const std::string& label, const char* color, const MinMaxDecimator& d,
              SeriesStyle style = SeriesStyle::line, double break_jump = 0, bool dashed = false) {
  Series s;
  s.label = label;
  s.color = color;
  s.style = style;
  s.break_jump = break_jump;
  s.dashed = dashed;
  s.points = d.points();
  return s;
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, std::isfinite(v) ? v : 0.0);
  return b;
}

std::string span_note(const char* what, double found, double required) {
  return std::string(what) + " span " + fmt("%.0f", found) + "° " + (found >= required ? "≥ " : "< ") +
         fmt("%.0f", required) + "° required" + (found >= required ? " (ok)" : " (too small)");
}

}  // namespace

std::string render_heading_plot(const std::string& log_path, const LogOptions& log, const ReferenceField& model,
                                const ModelOptions& model_opts, const Calibration<double>& cal,
                                const std::string& title) {
  const std::size_t n = columns();
  MinMaxDecimator ref(n), raw(n), mag(n), err(n), raw_err(n);
  LogSampleReader reader(log_path, log, model, model_opts, false);
  LogSample ls;
  while (reader.next(ls)) {
    const Sample<double>& s = ls.sample;
    const double D = deg_to_rad(ls.declination_deg);
    const Eigen::Vector3d h_cal = cal.apply(s.mag_raw);
    if (!s.has_reference_heading) {
      const EulerAngles<double> e = euler_from_quaternion(s.q_nb);
      raw.add(s.time_s, rad_to_deg(heading_from_field(s.mag_raw, e.pitch_rad, e.roll_rad, D)));
      mag.add(s.time_s, rad_to_deg(heading_from_field(h_cal, e.pitch_rad, e.roll_rad, D)));
      continue;
    }
    const EulerAngles<double> e = euler_from_quaternion(s.q_nb);
    ref.add(s.time_s, wrap_360_deg(rad_to_deg(e.heading_rad)));
    raw.add(s.time_s, rad_to_deg(heading_from_field(s.mag_raw, s.q_nb, D)));
    mag.add(s.time_s, rad_to_deg(heading_from_field(h_cal, s.q_nb, D)));
    err.add(s.time_s, rad_to_deg(heading_error(h_cal, s.q_nb, D)));
    raw_err.add(s.time_s, rad_to_deg(heading_error(s.mag_raw, s.q_nb, D)));
  }

  Figure f;
  f.title = title;
  f.subtitle = log_path + " (" + std::to_string(reader.summary().records) + " records)";
  f.width_px = figure_width_px;
  Panel h;
  h.title = "Heading: reference vs magnetometer";
  h.y_label = "heading (deg)";
  h.fixed_y = true;
  h.y_min = 0;
  h.y_max = 360;
  h.y_tick_step = 90;
  h.series.push_back(series("reference", c_ref, ref, SeriesStyle::dots));
  h.series.push_back(series("raw", c_raw, raw, SeriesStyle::dots));
  h.series.push_back(series("calibrated", c_cal, mag, SeriesStyle::dots));
  Panel e;
  e.title = "Heading error (magnetometer − reference, wrapped to ±180°)";
  e.y_label = "error (deg)";
  e.series.push_back(series("raw − reference", c_raw, raw_err, SeriesStyle::line, 180));
  e.series.push_back(series("calibrated − reference", c_cal, err, SeriesStyle::line, 180));
  HLine zero;
  zero.y = 0;
  zero.color = "#777777";
  e.hlines.push_back(zero);
  f.panels.push_back(std::move(h));
  f.panels.push_back(std::move(e));
  return render_svg(f);
}

std::string render_calibration_plot(const std::string& log_path, const LogOptions& log, const ReferenceField& model,
                                    const ModelOptions& model_opts, const Calibration<double>& cal,
                                    const CoverageReport<double>& coverage,
                                    const CoverageThresholds<double>& required, const std::string& subtitle) {
  LogSampleReader reader(log_path, log, model, model_opts, false);
  LogSample ls;
  const std::string svg = render_calibration_plot(
      log_path, [&](Sample<double>& s) {
        if (!reader.next(ls)) return false;
        s = ls.sample;
        return true;
      },
      cal, coverage, required, subtitle);
  return svg;
}

std::string render_calibration_plot(const std::string& log_path, const std::function<bool(Sample<double>&)>& next,
                                    const Calibration<double>& cal, const CoverageReport<double>& coverage,
                                    const CoverageThresholds<double>& required, const std::string& subtitle) {
  const std::size_t n = columns();
  MinMaxDecimator heading(n), pitch(n), roll(n), res[3] = {MinMaxDecimator(n), MinMaxDecimator(n), MinMaxDecimator(n)};
  MinMaxDecimator total_cal(n), total_model(n), incl_cal(n), incl_model(n);
  double roll_lo = std::numeric_limits<double>::infinity(), roll_hi = -roll_lo;
  Sample<double> s;
  long records = 0;
  while (next(s)) {
    ++records;
    const double t = s.time_s;
    const EulerAngles<double> e = euler_from_quaternion(s.q_nb);
    const double roll_deg = rad_to_deg(e.roll_rad);
    pitch.add(t, rad_to_deg(e.pitch_rad));
    roll.add(t, roll_deg);
    roll_lo = std::min(roll_lo, roll_deg);
    roll_hi = std::max(roll_hi, roll_deg);
    const Eigen::Vector3d h_cal = cal.apply(s.mag_raw);
    // Intensity does not depend on the attitude, inclination only on the tilt:
    // both are meaningful for rows without a reference heading too.
    total_cal.add(t, h_cal.norm());
    total_model.add(t, s.field_ned.norm());
    incl_cal.add(t, rad_to_deg(inclination_of(Eigen::Vector3d(s.q_nb.normalized() * h_cal))));
    incl_model.add(t, rad_to_deg(inclination_of(s.field_ned)));
    if (!s.has_reference_heading) continue;
    heading.add(t, wrap_360_deg(rad_to_deg(e.heading_rad)));
    const Eigen::Vector3d r = h_cal - s.field_body();
    for (int i = 0; i < 3; ++i) res[i].add(t, r(i));
  }

  Figure f;
  f.title = "magcal calibrate: coverage, residuals, calibrated field vs model";
  f.subtitle = log_path + " (" + std::to_string(records) + " records); " + subtitle;
  f.width_px = figure_width_px;
  f.panel_height_px = 200;

  Panel ph;
  ph.title = "Attitude coverage: reference heading";
  ph.note = span_note("heading", coverage.heading_span_deg, required.min_heading_span_deg);
  ph.y_label = "heading (deg)";
  ph.fixed_y = true;
  ph.y_min = 0;
  ph.y_max = 360;
  ph.y_tick_step = 90;
  ph.series.push_back(series("heading", c_ref, heading, SeriesStyle::dots));

  Panel pt;
  pt.title = "Attitude coverage: pitch and roll";
  pt.note = span_note("pitch", coverage.pitch_span_deg, required.min_pitch_span_deg) + "; " +
            span_note("roll", coverage.roll_span_deg, required.min_roll_span_deg) +
            "; dashed: lowest value + required span";
  pt.y_label = "angle (deg)";
  pt.series.push_back(series("pitch", c_axis[0], pitch));
  pt.series.push_back(series("roll", c_axis[2], roll, SeriesStyle::line, 180));
  if (pitch.count() > 0) {
    Band b;
    b.y_lo = coverage.pitch_min_deg;
    b.y_hi = coverage.pitch_max_deg;
    b.color = c_axis[0];
    b.label = "pitch range";
    pt.bands.push_back(b);
    HLine req;
    req.y = coverage.pitch_min_deg + required.min_pitch_span_deg;
    req.color = c_axis[0];
    req.label = "pitch needed";
    pt.hlines.push_back(req);
  }
  if (roll_lo <= roll_hi) {
    Band b;
    b.y_lo = roll_lo;
    b.y_hi = roll_hi;
    b.color = c_axis[2];
    b.label = "roll range";
    pt.bands.push_back(b);
    HLine req;
    req.y = roll_lo + required.min_roll_span_deg;
    req.color = c_axis[2];
    req.label = "roll needed";
    pt.hlines.push_back(req);
  }

  Panel pr;
  pr.title = "Residuals: calibrated − model field, body axes";
  pr.y_label = "residual (µT)";
  const char* names[3] = {"x (forward)", "y (right)", "z (down)"};
  for (int i = 0; i < 3; ++i) pr.series.push_back(series(names[i], c_axis[i], res[i]));

  Panel pf;
  pf.title = "Total intensity: calibrated vs model";
  pf.y_label = "|h| (µT)";
  pf.series.push_back(series("calibrated |h|", c_cal, total_cal));
  pf.series.push_back(series("model F", c_model, total_model, SeriesStyle::line, 0, true));

  Panel pi;
  pi.title = "Inclination: calibrated (rotated to NED with the reference attitude) vs model";
  pi.y_label = "inclination (deg)";
  pi.series.push_back(series("calibrated", c_cal, incl_cal));
  pi.series.push_back(series("model", c_model, incl_model, SeriesStyle::line, 0, true));

  for (Panel* p : {&ph, &pt, &pr, &pf, &pi}) f.panels.push_back(std::move(*p));
  return render_svg(f);
}

}  // namespace magcal::cli
