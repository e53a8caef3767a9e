#include "plot_reports.hpp"
#include "text.hpp"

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
const char* const c_excluded = "#7f7f7f";
const char* const c_no_ref = "#bcbd22";

/// Field view: points kept per series and projection (StrideDecimator); 4
/// projections × 2 series × 600 squares ≈ 150 kB of SVG.
constexpr std::size_t field_view_points = 600;

/// Heading dots: the reference large and pale underneath, raw medium, calibrated
/// small on top, so that all three stay visible where they agree.
Series heading_dots(const std::string& label, const char* color, const MinMaxDecimator& d, double dot_px,
                    double opacity) {
  Series s;
  s.label = label;
  s.color = color;
  s.style = SeriesStyle::dots;
  s.dot_px = dot_px;
  s.opacity = opacity;
  s.points = d.points();
  return s;
}

Series wrapped_line(const std::string& label, const char* color, const MinMaxDecimator& d) {
  Series s;
  s.label = label;
  s.color = color;
  s.wrap_period = 360;
  s.points = d.points();
  return s;
}

XBands xbands(const SpanCollector& c, const char* color, const std::string& label) {
  XBands b;
  b.spans = c.spans();
  b.color = color;
  b.label = label;
  return b;
}

Panel heading_panel(const std::string& title) {
  Panel h;
  h.title = title;
  h.y_label = "heading (deg)";
  h.fixed_y = true;
  h.y_min = 0;
  h.y_max = 360;
  h.y_tick_step = 90;
  return h;
}

HLine zero_line() {
  HLine zero;
  zero.y = 0;
  zero.color = "#777777";
  return zero;
}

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


/// The heading-error panel of the heading and monitor plots: raw and calibrated
/// minus reference (deg, wrapped), with the zero line.
Panel error_panel(const std::string& title, const std::string& y_label, const MinMaxDecimator& raw_err,
                  const MinMaxDecimator& cal_err) {
  Panel e;
  e.title = title;
  e.y_label = y_label;
  e.series.push_back(wrapped_line("raw − reference", c_raw, raw_err));
  e.series.push_back(wrapped_line("calibrated − reference", c_cal, cal_err));
  e.hlines.push_back(zero_line());
  return e;
}

std::string span_note(const char* what, double found, double required) {
  return std::string(what) + " span " + fmt("%.0f", found) + "° " + (found >= required ? "≥ " : "< ") +
         fmt("%.0f", required) + "° required" + (found >= required ? " (ok)" : " (too small)");
}

}  // namespace

HeadingPlot::HeadingPlot()
    : ref_(columns()), raw_(columns()), cal_(columns()), err_(columns()), raw_err_(columns()) {}

void HeadingPlot::add(double t, const HeadingComparison<double>& c, bool excluded) {
  ref_.add(t, rad_to_deg(c.reference_rad));
  raw_.add(t, rad_to_deg(c.raw_rad));
  cal_.add(t, rad_to_deg(c.calibrated_rad));
  err_.add(t, rad_to_deg(c.calibrated_error_rad));
  raw_err_.add(t, rad_to_deg(c.raw_error_rad));
  excluded_.add(t, excluded);
  no_ref_.add(t, false);
}

void HeadingPlot::add_tilt_only(double t, const HeadingComparison<double>& c) {
  raw_.add(t, rad_to_deg(c.raw_rad));
  cal_.add(t, rad_to_deg(c.calibrated_rad));
  excluded_.add(t, false);
  no_ref_.add(t, true);
}

std::string HeadingPlot::render(const std::string& title, const std::string& subtitle,
                                const std::string& excluded_label) const {
  Figure f;
  f.title = title;
  f.subtitle = subtitle;
  f.width_px = figure_width_px;
  const std::string no_ref_label = "no reference heading";
  Panel h = heading_panel("Heading: reference vs magnetometer");
  h.series.push_back(heading_dots("reference", c_ref, ref_, 6, 0.25));
  h.series.push_back(heading_dots("raw", c_raw, raw_, 3.5, 0.75));
  h.series.push_back(heading_dots("calibrated", c_cal, cal_, 2, 1));
  Panel e = error_panel("Heading error (magnetometer − reference, wrapped to ±180°)", "error (deg)", raw_err_, err_);
  for (Panel* p : {&h, &e}) {
    p->x_bands.push_back(xbands(excluded_, c_excluded, excluded_label));
    p->x_bands.push_back(xbands(no_ref_, c_no_ref, no_ref_label));
  }
  if (excluded_.rows_in() > 0)
    e.note = std::to_string(excluded_.rows_in()) + " rows shaded grey: " + excluded_label;
  f.panels.push_back(std::move(h));
  f.panels.push_back(std::move(e));
  return render_svg(f);
}

namespace {

/// Colour of an event kind of the online calibrator (names as in to_string(OnlineEventKind)).
const char* event_color(const std::string& kind) {
  if (kind == "calibrated" || kind == "recalibrated") return "#2ca02c";
  if (kind == "refined") return "#98df8a";
  if (kind == "rejected") return "#7f7f7f";
  if (kind == "disturbed") return "#ff7f0e";
  if (kind == "environment_changed") return "#d62728";
  if (kind == "recalibrating") return "#9467bd";
  if (kind == "cleared") return "#17becf";
  if (kind == "time_offset") return "#bcbd22";
  return "#8c564b";
}

}  // namespace

MonitorPlot::MonitorPlot() : err_(columns()), raw_err_(columns()), ref_(columns()), cal_(columns()) {}

void MonitorPlot::add(double t, const HeadingComparison<double>& c, bool has_reference, bool calibrated,
                      bool trusted) {
  uncalibrated_.add(t, !calibrated);
  untrusted_.add(t, calibrated && !trusted);
  if (calibrated) cal_.add(t, rad_to_deg(c.calibrated_rad));
  if (!has_reference) return;
  ref_.add(t, rad_to_deg(c.reference_rad));
  raw_err_.add(t, rad_to_deg(c.raw_error_rad));
  if (calibrated) err_.add(t, rad_to_deg(c.calibrated_error_rad));
}

void MonitorPlot::add_event(double t, const std::string& kind) {
  std::size_t k = 0;
  while (k < kinds_.size() && kinds_[k] != kind) ++k;
  if (k == kinds_.size()) {
    kinds_.push_back(kind);
    events_.emplace_back(400);  // markers per kind at most: more would be one grey smear at 1000 px
  }
  events_[k].add(t, 0.0);
}

std::string MonitorPlot::render(const std::string& title, const std::string& subtitle) const {
  Figure f;
  f.title = title;
  f.subtitle = subtitle;
  f.width_px = figure_width_px;
  Panel e = error_panel("Heading deviation (wrapped to ±180°) and events", "deviation (deg)", raw_err_, err_);
  std::size_t n_events = 0;
  for (std::size_t k = 0; k < kinds_.size(); ++k) {
    VLines v;
    v.label = kinds_[k];
    v.color = event_color(kinds_[k]);
    v.dashed = kinds_[k] == "rejected";
    for (const PlotPoint& p : events_[k].points()) v.x.push_back(p.x);
    n_events += events_[k].count();
    e.vlines.push_back(std::move(v));
  }
  e.note = std::to_string(n_events) + " events (vertical lines); shaded: no calibration yet, heading not trusted";
  Panel h = heading_panel("Heading: reference vs calibrated (the calibration held at each sample)");
  h.series.push_back(heading_dots("reference", c_ref, ref_, 6, 0.25));
  h.series.push_back(heading_dots("calibrated", c_cal, cal_, 2, 1));
  for (Panel* p : {&e, &h}) {
    p->x_bands.push_back(xbands(uncalibrated_, c_excluded, "uncalibrated"));
    p->x_bands.push_back(xbands(untrusted_, c_raw, "not trusted"));
  }
  f.panels.push_back(std::move(e));
  f.panels.push_back(std::move(h));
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
  SpanCollector no_ref;
  // Field view: [0..2] body x–y, x–z, y–z; [3] levelled horizontal plane.
  std::vector<StrideDecimator> view_raw(4, StrideDecimator(field_view_points)),
      view_cal(4, StrideDecimator(field_view_points));
  double f_sum = 0, h_sum = 0;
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
    const Eigen::Vector3d h_cal = cal.apply(s.mag_raw_uT);
    // Intensity does not depend on the attitude, inclination only on the tilt:
    // both are meaningful for rows without a reference heading too.
    total_cal.add(t, h_cal.norm());
    total_model.add(t, s.field_ned_uT.norm());
    incl_cal.add(t, rad_to_deg(inclination_of(Eigen::Vector3d(s.q_nb.normalized() * h_cal))));
    incl_model.add(t, rad_to_deg(inclination_of(s.field_ned_uT)));
    f_sum += s.field_ned_uT.norm();
    h_sum += std::hypot(s.field_ned_uT.x(), s.field_ned_uT.y());
    // Levelled with the tilt only: Ry(θ) Rx(φ) h_b (heading.hpp), whose horizontal part has length H at any heading.
    const double cp = std::cos(e.pitch_rad), sp = std::sin(e.pitch_rad), cr = std::cos(e.roll_rad),
                 sr = std::sin(e.roll_rad);
    const auto add_views = [&](std::vector<StrideDecimator>& v, const Eigen::Vector3d& b) {
      v[0].add(b.x(), b.y());
      v[1].add(b.x(), b.z());
      v[2].add(b.y(), b.z());
      v[3].add(cp * b.x() + sp * (sr * b.y() + cr * b.z()), cr * b.y() - sr * b.z());
    };
    add_views(view_raw, s.mag_raw_uT);
    add_views(view_cal, h_cal);
    no_ref.add(t, !s.has_reference_heading);
    if (!s.has_reference_heading) continue;
    heading.add(t, wrap_360_deg(rad_to_deg(e.heading_rad)));
    const Eigen::Vector3d r = h_cal - s.field_body_uT();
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
  const std::string no_ref_label = "no reference heading (not in the reference-aided fit)";
  ph.x_bands.push_back(xbands(no_ref, c_no_ref, no_ref_label));

  Panel pt;
  pt.title = "Attitude coverage: pitch and roll";
  pt.note = span_note("pitch", coverage.pitch_span_deg, required.min_pitch_span_deg) + "; " +
            span_note("roll", coverage.roll_span_deg, required.min_roll_span_deg) +
            "; dashed: lowest value + required span";
  pt.y_label = "angle (deg)";
  pt.series.push_back(series("pitch", c_axis[0], pitch));
  Series roll_series = series("roll", c_axis[2], roll);
  roll_series.wrap_period = 360;  // ±180°: runs out of the panel, no vertical line
  pt.series.push_back(std::move(roll_series));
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

  const double F = records > 0 ? f_sum / static_cast<double>(records) : 0.0;
  const double H = records > 0 ? h_sum / static_cast<double>(records) : 0.0;
  f.scatter_title = "Field view: raw and calibrated readings (µT, equal scales)";
  f.scatter_note = "calibrated readings lie on or inside the model circle |h| = " + fmt("%.1f", F) +
                   " µT (levelled: on H = " + fmt("%.1f", H) +
                   " µT); a wrong unit, axis or sign shows as a cloud of another size or shape";
  const char* view_names[4][3] = {{"body x–y", "x (µT)", "y (µT)"},
                                  {"body x–z", "x (µT)", "z (µT)"},
                                  {"body y–z", "y (µT)", "z (µT)"},
                                  {"levelled (reference tilt)", "forward (µT)", "right (µT)"}};
  for (int k = 0; k < 4; ++k) {
    ScatterPanel sp;
    sp.title = view_names[k][0];
    sp.x_label = view_names[k][1];
    sp.y_label = view_names[k][2];
    Series raw_s, cal_s;
    raw_s.label = "raw";
    raw_s.color = c_raw;
    raw_s.dot_px = 2.5;
    raw_s.opacity = 0.6;
    raw_s.points = view_raw[static_cast<std::size_t>(k)].points();
    cal_s.label = "calibrated";
    cal_s.color = c_cal;
    cal_s.dot_px = 2;
    cal_s.opacity = 0.8;
    cal_s.points = view_cal[static_cast<std::size_t>(k)].points();
    sp.series.push_back(std::move(raw_s));
    sp.series.push_back(std::move(cal_s));
    Circle c;
    c.r = k < 3 ? F : H;
    c.color = c_model;
    c.label = k < 3 ? "model |h|" : "model H";
    sp.circles.push_back(c);
    f.scatter.push_back(std::move(sp));
  }
  return render_svg(f);
}

}  // namespace magcal::cli
