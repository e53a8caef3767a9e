#include "magcal/environment_monitor.hpp"
#include "test_support.hpp"

// The benchmark's walks (simulate.hpp + a residual calibration error); see its header.
#include "../bench/monitor_walk.hpp"

#include <limits>
#include <string>
#include <vector>

using namespace magcal;
using magcal::bench::Bump;
using magcal::bench::MonitorWalk;

namespace {

template <class S> struct Run {
  std::vector<MonitorEvent<S>> events;
  MonitorState final_state{MonitorState::ok};
  bool recal{false};
  int count(MonitorState to) const {
    int n = 0;
    for (const auto& e : events) n += e.kind == MonitorEventKind::state_changed && e.to == to ? 1 : 0;
    return n;
  }
  int recal_count() const {
    int n = 0;
    for (const auto& e : events) n += e.kind == MonitorEventKind::recalibration_requested ? 1 : 0;
    return n;
  }
  const MonitorEvent<S>* first(MonitorState to) const {
    for (const auto& e : events)
      if (e.kind == MonitorEventKind::state_changed && e.to == to) return &e;
    return nullptr;
  }
  const MonitorEvent<S>* first_recal() const {
    for (const auto& e : events)
      if (e.kind == MonitorEventKind::recalibration_requested) return &e;
    return nullptr;
  }
};

template <class S> Run<S> run_walk(const MonitorWalk& walk) {
  EnvironmentMonitor<S> mon;
  Run<S> r;
  for (const MonitorSample<double>& s : bench::monitor_samples(walk))
    for (const auto& e : mon.update(bench::cast_sample<S>(s))) r.events.push_back(e);
  r.final_state = mon.state();
  r.recal = mon.recalibration_requested();
  return r;
}

// Noise-free, constant attitude (level, heading 30°), 50 Hz; `extra_ned(t)` is added
// to the true field.
template <class S, class F>
Run<S> run_exact(double seconds, F extra_ned, bool heading_valid = true, const MonitorConfig<S>& cfg = {}) {
  EnvironmentMonitor<S> mon(cfg);
  Run<S> r;
  const Vector3<double> m = bench::calgary_field_ned();
  const Quaternion<double> q = quaternion_from_euler(EulerAngles<double>{deg_to_rad(30.0), 0.0, 0.0});
  for (long k = 0; k < static_cast<long>(seconds * 50); ++k) {
    const double t = static_cast<double>(k) / 50.0;
    MonitorSample<S> s;
    s.time_s = static_cast<S>(t);
    s.field_body_uT = (q.conjugate() * (m + extra_ned(t))).template cast<S>();
    s.q_nb = q.cast<S>();
    s.field_ned_uT = m.cast<S>();
    s.heading_valid = heading_valid;
    for (const auto& e : mon.update(s)) r.events.push_back(e);
  }
  r.final_state = mon.state();
  r.recal = mon.recalibration_requested();
  return r;
}

}  // namespace

TEMPLATE_TEST_CASE("monitor: a step is detected at the expected times (noise-free)", "[environment_monitor]", float,
                   double) {
  using S = TestType;
  // 10 µT north from t = 10.05 s (mid-block: block [10.0, 10.1) is 40 % disturbed).
  const Run<S> r = run_exact<S>(16.0, [](double t) {
    return t >= 10.05 ? Vector3<double>(10, 0, 0) : Vector3<double>::Zero();
  });
  REQUIRE(r.events.size() == 3);
  // disturbed when the 0.3 s mean of blocks (4, 10, ...) first exceeds 4 µT:
  // after block [10.1, 10.2), i.e. at its last sample t = 10.18 s.
  CHECK(r.events[0].to == MonitorState::disturbed);
  CHECK(r.events[0].time_s == Approx(10.18).margin(0.03));
  CHECK(r.events[0].reason == MonitorReason::inclination_deviation);  // north mostly moves the dip
  // environment_changed once 12 full blocks (1.2 s) sat steadily at 10 µT: the
  // partial block leaves the window after block [11.2, 11.3).
  CHECK(r.events[1].to == MonitorState::environment_changed);
  CHECK(r.events[1].from == MonitorState::disturbed);
  CHECK(r.events[1].reason == MonitorReason::world_offset);
  CHECK(r.events[1].time_s == Approx(11.28).margin(0.03));
  CHECK(r.events[1].deviation_uT == Approx(10).margin(0.01));
  CHECK(r.events[1].onset_time_s == Approx(10.0).margin(0.03));
  // recalibration after 3 s + 2 blocks of uninterrupted deviation (32 blocks from 10.0 s).
  CHECK(r.events[2].kind == MonitorEventKind::recalibration_requested);
  CHECK(r.events[2].reason == MonitorReason::persisted);
  CHECK(r.events[2].time_s == Approx(13.18).margin(0.03));
  CHECK(r.final_state == MonitorState::environment_changed);
  CHECK(r.recal);
  const std::string words = describe(r.events[1]);
  CHECK(words.find("disturbed -> environment_changed (world_offset") != std::string::npos);
  CHECK(words.find("fixed in the world") != std::string::npos);
  CHECK(words.find("deviation 10.0 µT") != std::string::npos);
}

TEMPLATE_TEST_CASE("monitor: persistent 10 µT steps in a noisy walk are environment_changed within 2 s",
                   "[environment_monitor]", float, double) {
  using S = TestType;
  const Vector3<double> m = bench::calgary_field_ned();
  const std::vector<Vector3<double>> dirs = {m.normalized(), -m.normalized(), Vector3<double>(0, 1, 0),
                                             Vector3<double>(0, 0, 1)};
  for (std::size_t d = 0; d < dirs.size(); ++d) {
    MonitorWalk walk;
    walk.duration_s = 26.0;
    walk.seed = 11 + d;
    Disturbance step;
    step.t_start_s = 20.0;
    step.field_uT = 10.0 * dirs[d];
    step.persistent = true;
    walk.disturbances.push_back(step);
    const Run<S> r = run_walk<S>(walk);
    INFO("direction " << d);
    const MonitorEvent<S>* ch = r.first(MonitorState::environment_changed);
    REQUIRE(ch);
    // 12 full blocks after the onset block: ≈1.2 s (the step starts on a block boundary).
    CHECK(ch->time_s >= S(20.0 + 1.1));
    CHECK(ch->time_s <= S(22.0));
    CHECK(ch->reason == MonitorReason::world_offset);
    const MonitorEvent<S>* dist = r.first(MonitorState::disturbed);
    REQUIRE(dist);
    CHECK(dist->time_s > S(20.0));
    CHECK(dist->time_s < S(20.5));
    const MonitorEvent<S>* rc = r.first_recal();
    REQUIRE(rc);
    CHECK(rc->time_s >= S(23.0));
    CHECK(r.count(MonitorState::environment_changed) == 1);
  }
  // Fixed on the device (a new case): steady in the body frame.
  MonitorWalk walk;
  walk.duration_s = 26.0;
  walk.seed = 5;
  Disturbance dev;
  dev.t_start_s = 20.0;
  dev.field_uT = Vector3<double>(0, 10, 0);
  dev.in_body_frame = true;
  dev.persistent = true;
  walk.disturbances.push_back(dev);
  const Run<S> r = run_walk<S>(walk);
  const MonitorEvent<S>* ch = r.first(MonitorState::environment_changed);
  REQUIRE(ch);
  CHECK(ch->time_s <= S(22.0));
  CHECK((ch->reason == MonitorReason::device_offset || ch->reason == MonitorReason::world_offset));
}

TEMPLATE_TEST_CASE("monitor: clean walking gives no events", "[environment_monitor]", float, double) {
  using S = TestType;
  for (bool heading : {true, false}) {
    for (Scenario sc : {Scenario::dangling, Scenario::handheld}) {
    MonitorWalk walk;
    walk.scenario = sc;
    walk.duration_s = 300.0;
    walk.seed = 42;
    walk.heading_valid = heading;
    const Run<S> r = run_walk<S>(walk);
    CHECK(r.events.empty());
    CHECK(r.final_state == MonitorState::ok);
    CHECK_FALSE(r.recal);
    }
  }
}

TEMPLATE_TEST_CASE("monitor: short transients flag disturbed, never a recalibration", "[environment_monitor]", float,
                   double) {
  using S = TestType;
  const Vector3<double> m = bench::calgary_field_ned();
  for (bool bump : {true, false}) {
    for (double dur : {0.5, 2.0, 2.9}) {
      MonitorWalk walk;
      walk.duration_s = 30.0;
      walk.seed = 3;
      if (bump) {
        walk.bumps.push_back(Bump{20.0, dur, 30.0 * m.normalized(), false});
      } else {
        Disturbance tr;
        tr.t_start_s = 20.0;
        tr.duration_s = dur;
        tr.field_uT = 30.0 * m.normalized();
        walk.disturbances.push_back(tr);
      }
      const Run<S> r = run_walk<S>(walk);
      INFO((bump ? "raised cosine " : "box ") << dur << " s");
      CHECK(r.count(MonitorState::disturbed) == 1);
      CHECK(r.recal_count() == 0);
      CHECK(r.final_state == MonitorState::ok);  // and it clears afterwards
      // A varying transient (a passing car) is never steady: no environment_changed.
      // A box of 2–2.9 s is indistinguishable from a step while it lasts, so it may
      // raise environment_changed (see the header), but never a recalibration.
      if (bump || dur < 1.3) CHECK(r.count(MonitorState::environment_changed) == 0);
      const MonitorEvent<S>* back = r.first(MonitorState::ok);
      REQUIRE(back);
      CHECK(back->reason == MonitorReason::deviation_cleared);
      CHECK(back->time_s > S(20.0 + dur));
      CHECK(back->time_s < S(20.0 + dur + 1.5));
    }
  }
}

TEMPLATE_TEST_CASE("monitor: a heading-only deviation is disturbed with reason heading_deviation",
                   "[environment_monitor]", float, double) {
  using S = TestType;
  // The field turned 10° about the vertical: 2.8 µT of vector change (below
  // enter_uT) but 10° of heading residual (above heading_enter_deg).
  const Vector3<double> m = bench::calgary_field_ned();
  const Matrix3<double> Rz = Eigen::AngleAxis<double>(deg_to_rad(10.0), Vector3<double>::UnitZ()).toRotationMatrix();
  const Vector3<double> delta = Rz * m - m;
  const Run<S> r = run_exact<S>(15.0, [&](double t) { return t >= 10.0 ? delta : Vector3<double>::Zero(); });
  const MonitorEvent<S>* d = r.first(MonitorState::disturbed);
  REQUIRE(d);
  CHECK(d->reason == MonitorReason::heading_deviation);
  CHECK(d->has_heading);
  CHECK(std::abs(d->heading_diff_deg) > S(6));
  CHECK(d->time_s < S(10.5));
  // The vector deviation stays below enter_uT: a heading residual alone never
  // raises environment_changed (the reference may be the one that is off).
  CHECK(r.count(MonitorState::environment_changed) == 0);
  CHECK(r.recal_count() == 0);
  CHECK(r.final_state == MonitorState::disturbed);
  // Without a reference heading the same change is invisible (intensity and dip unchanged).
  const Run<S> r2 = run_exact<S>(15.0, [&](double t) { return t >= 10.0 ? delta : Vector3<double>::Zero(); }, false);
  CHECK(r2.events.empty());
}

TEMPLATE_TEST_CASE("monitor: a stated reference heading accuracy widens the heading limits",
                   "[environment_monitor]", float, double) {
  using S = TestType;
  // The same 10° heading-only change as above, against limits widened by the
  // stated reference accuracy σ: 6°·σ/1° to enter, 4°·σ/1° to clear.
  const Vector3<double> m = bench::calgary_field_ned();
  const Matrix3<double> Rz = Eigen::AngleAxis<double>(deg_to_rad(10.0), Vector3<double>::UnitZ()).toRotationMatrix();
  const Vector3<double> delta = Rz * m - m;
  const auto change = [&](double t) { return t >= 10.0 ? delta : Vector3<double>::Zero(); };
  MonitorConfig<S> cfg;
  cfg.reference_heading_sigma_deg = S(1.5);  // enter 9°: 10° still trips
  CHECK(effective_heading_enter_deg(cfg) == Approx(9.0));
  CHECK(effective_heading_exit_deg(cfg) == Approx(6.0));
  const Run<S> r15 = run_exact<S>(15.0, change, true, cfg);
  REQUIRE(r15.first(MonitorState::disturbed));
  CHECK(r15.first(MonitorState::disturbed)->reason == MonitorReason::heading_deviation);
  cfg.reference_heading_sigma_deg = S(2);  // enter 12°: a 10° residual is within the reference's own error
  const Run<S> r2 = run_exact<S>(15.0, change, true, cfg);
  CHECK(r2.events.empty());
  cfg.reference_heading_sigma_deg = S(0.5);  // a better reference than nominal keeps the limits
  CHECK(effective_heading_enter_deg(cfg) == Approx(6.0));
  CHECK(effective_heading_exit_deg(cfg) == Approx(4.0));
  cfg.reference_heading_sigma_deg = std::numeric_limits<S>::quiet_NaN();
  CHECK(validate(cfg) == Status::invalid_input);
}

TEMPLATE_TEST_CASE("monitor: a calibration's own noise widens the limits", "[environment_monitor]", float, double) {
  using S = TestType;
  // A calibration accepted with a per-sample heading error σ widens the heading
  // limits by σ / 1.55° (the nominal floor they were set for), and one whose data
  // deviated from the local field by an RMS D widens the deviation limits by
  // hypot(1, 2.5·D / enter_uT): the noise it was accepted with is no disturbance.
  const Vector3<double> m = bench::calgary_field_ned();
  const Matrix3<double> Rz = Eigen::AngleAxis<double>(deg_to_rad(10.0), Vector3<double>::UnitZ()).toRotationMatrix();
  const Vector3<double> turn = Rz * m - m;  // 10° heading-only change
  MonitorConfig<S> cfg;
  cfg.heading_noise_sigma_deg = S(3.1);  // 2 × the nominal floor: enter 12°, exit 8°
  CHECK(effective_heading_enter_deg(cfg) == Approx(12.0));
  CHECK(effective_heading_exit_deg(cfg) == Approx(8.0));
  CHECK(run_exact<S>(15.0, [&](double t) { return t >= 10.0 ? turn : Vector3<double>::Zero(); }, true, cfg)
            .events.empty());
  cfg.heading_noise_sigma_deg = S(1);  // below the floor: the nominal limits
  CHECK(effective_heading_enter_deg(cfg) == Approx(6.0));
  cfg.reference_heading_sigma_deg = S(2.5);  // the larger ratio wins
  cfg.heading_noise_sigma_deg = S(3.1);
  CHECK(effective_heading_enter_deg(cfg) == Approx(15.0));

  // A steady 6 µT step along the field: disturbed at the nominal 4 µT, nothing
  // when the calibration's data deviated by 3 µT RMS (enter hypot(4, 7.5) = 8.5 µT).
  const Vector3<double> step = 6.0 * m.normalized();
  const auto along = [&](double t) { return t >= 10.0 ? step : Vector3<double>::Zero(); };
  MonitorConfig<S> nominal;
  CHECK(deviation_scale(nominal) == Approx(1.0));
  CHECK(run_exact<S>(15.0, along, true, nominal).first(MonitorState::disturbed));
  MonitorConfig<S> noisy;
  // 3 µT: data deviating by (1.08, 1.44) µT, 1.8 µT RMS, with 2.4 µT predicted by the
  // calibration's own uncertainty (a prediction that is not finite or negative counts as none).
  noisy.field_noise_uT = calibration_field_noise_uT(S(1.08), S(1.44), S(2.4));
  CHECK(noisy.field_noise_uT == Approx(3.0));
  CHECK(calibration_field_noise_uT(S(1.08), S(1.44), S(NAN)) == Approx(1.8));
  CHECK(calibration_field_noise_uT(S(1.08), S(1.44), S(-1)) == Approx(1.8));
  CHECK(deviation_scale(noisy) == Approx(8.5 / 4.0));
  CHECK(run_exact<S>(15.0, along, true, noisy).events.empty());
  // The same through the setter, as the online calibrator does on acceptance.
  EnvironmentMonitor<S> mon;
  mon.set_calibration_noise(S(3.1), S(3));
  CHECK(mon.config().field_noise_uT == S(3));
  CHECK(mon.config().heading_noise_sigma_deg == S(3.1));
  mon.set_calibration_noise(std::numeric_limits<S>::quiet_NaN(), S(-1));  // ignored
  CHECK(mon.config().field_noise_uT == S(3));
  noisy.field_noise_uT = S(-1);
  CHECK(validate(noisy) == Status::invalid_input);
}

TEMPLATE_TEST_CASE("monitor: bad samples and bad config are rejected", "[environment_monitor]", float, double) {
  using S = TestType;
  MonitorConfig<S> bad;
  bad.exit_uT = S(5);  // above enter_uT
  const char* why = nullptr;
  CHECK(validate(bad, &why) == Status::invalid_input);
  CHECK(std::string(why) == "exit_uT must not exceed enter_uT");
  EnvironmentMonitor<S> mon(bad);
  CHECK(mon.config_status() == Status::invalid_input);
  CHECK(mon.config().exit_uT == S(2.5));  // defaults used instead
  CHECK(validate(MonitorConfig<S>{}) == Status::ok);

  MonitorSample<S> s;
  s.time_s = S(1);
  s.field_ned_uT = bench::calgary_field_ned().cast<S>();
  s.field_body_uT = s.field_ned_uT;
  CHECK(mon.update(s).empty());
  s.time_s = S(0.5);  // backwards
  CHECK(mon.update(s).empty());
  s.time_s = S(2);
  s.field_body_uT.x() = std::numeric_limits<S>::quiet_NaN();
  CHECK(mon.update(s).empty());
  CHECK(mon.rejected() == 2);
  CHECK(mon.state() == MonitorState::ok);
  mon.reset();
  CHECK_FALSE(mon.recalibration_requested());
}

TEMPLATE_TEST_CASE("monitor: a lasting deviation that is never steady becomes persistent_deviation",
                   "[environment_monitor]", float, double) {
  using S = TestType;
  // 5–13 µT along the field, oscillating at 0.7 Hz from t = 10 s: never steady,
  // always above exit_uT.
  const Vector3<double> u = bench::calgary_field_ned().normalized();
  const Run<S> r = run_exact<S>(16.0, [&](double t) {
    return t >= 10.0 ? Vector3<double>((9.0 + 4.0 * std::sin(2 * pi<double>() * 0.7 * (t - 10.0))) * u)
                     : Vector3<double>::Zero();
  });
  const MonitorEvent<S>* d = r.first(MonitorState::disturbed);
  REQUIRE(d);
  CHECK(d->time_s < S(10.5));
  const MonitorEvent<S>* ch = r.first(MonitorState::environment_changed);
  REQUIRE(ch);
  CHECK(ch->reason == MonitorReason::persistent_deviation);
  // 3 s + 2 blocks of uninterrupted deviation from the block starting at 10.0 s.
  CHECK(ch->time_s >= S(13.1));
  CHECK(ch->time_s <= S(13.3));
  REQUIRE(r.first_recal());
  CHECK(r.first_recal()->time_s == ch->time_s);
  CHECK(describe(*ch).find("without a break") != std::string::npos);
}
