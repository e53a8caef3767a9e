// Environment-monitor benchmark: detection latency of persistent steps, false
// events over clean walking, and transients that must not request recalibration.
// Walks come from bench/walk_sim.hpp (50 Hz, 0.3 µT / 0.5° tilt / 1° heading noise).
//
// Usage: bench_monitor [--quick]   (--quick: 10 min instead of 1 h of clean walking)
#include "magcal/environment_monitor.hpp"
#include "walk_sim.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

using namespace magcal;
using namespace magcal::bench;

namespace {

struct Counts {
  int disturbed{0}, changed{0}, recal{0};
  double first_disturbed_s{-1}, first_changed_s{-1}, first_recal_s{-1};
  double max_deviation_uT{0};  ///< largest detection-window deviation seen
};

Counts run(Walk& walk, double duration_s, double rate_hz = 50) {
  EnvironmentMonitor<double> mon;
  Counts c;
  const long n = static_cast<long>(duration_s * rate_hz);
  for (long i = 0; i < n; ++i) {
    const MonitorSample<double> s = walk.next();
    c.max_deviation_uT = std::max(c.max_deviation_uT, mon.current().deviation_uT);
    for (const MonitorEvent<double>& ev : mon.update(s)) {
      if (ev.kind == MonitorEventKind::recalibration_requested) {
        ++c.recal;
        if (c.first_recal_s < 0) c.first_recal_s = ev.time_s;
      } else if (ev.to == MonitorState::disturbed) {
        ++c.disturbed;
        if (c.first_disturbed_s < 0) c.first_disturbed_s = ev.time_s;
      } else if (ev.to == MonitorState::environment_changed) {
        ++c.changed;
        if (c.first_changed_s < 0) c.first_changed_s = ev.time_s;
      }
    }
  }
  return c;
}

struct Dir {
  const char* name;
  Vector3<double> unit;
  bool body;
};

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const Vector3<double> m = model_field_ned();
  const Vector3<double> along = m.normalized();
  const Vector3<double> east(0, 1, 0);
  const Vector3<double> horiz_perp = Vector3<double>(-m.y(), m.x(), 0).normalized();
  const Vector3<double> dip_perp = horiz_perp.cross(along).normalized();
  const std::vector<Dir> dirs = {
      {"along field (NED)", along, false},        {"against field (NED)", -along, false},
      {"north (NED)", Vector3<double>(1, 0, 0), false}, {"east (NED)", east, false},
      {"down (NED)", Vector3<double>(0, 0, 1), false},  {"horiz. perp. (NED)", horiz_perp, false},
      {"dip-plane perp. (NED)", dip_perp, false}, {"body x (device)", Vector3<double>(1, 0, 0), true},
      {"body y (device)", Vector3<double>(0, 1, 0), true}, {"body z (device)", Vector3<double>(0, 0, 1), true},
  };
  const int seeds = 5;
  const double t_step = 30.0;

  std::printf("# bench_monitor%s — EnvironmentMonitor<double>, default MonitorConfig\n", quick ? " --quick" : "");
  std::printf("# walk: bench/walk_sim.hpp, 50 Hz, noise 0.3 uT / tilt 0.5 deg / heading 1 deg, %d seeds\n\n", seeds);

  std::printf("## 1. Persistent steps at t=%.0f s: latency after onset (max over seeds), s; '-' = not detected in 10 s\n",
              t_step);
  std::printf("| step uT | direction | heading | disturbed | environment_changed | recalibration |\n");
  std::printf("|---:|---|---|---:|---:|---:|\n");
  for (double mag : {5.0, 10.0, 20.0}) {
    for (const Dir& d : dirs) {
      for (bool hv : {true, false}) {
        double worst[3] = {0, 0, 0};
        bool missed[3] = {false, false, false};
        for (int seed = 1; seed <= seeds; ++seed) {
          WalkConfig wc;
          wc.seed = static_cast<unsigned>(seed);
          wc.heading_valid = hv;
          Walk walk(wc);
          Disturbance dist;
          dist.start_s = t_step;
          dist.vec_uT = mag * d.unit;
          dist.body_fixed = d.body;
          walk.disturbances.push_back(dist);
          const Counts c = run(walk, t_step + 10.0);
          const double firsts[3] = {c.first_disturbed_s, c.first_changed_s, c.first_recal_s};
          for (int k = 0; k < 3; ++k) {
            if (firsts[k] < t_step) missed[k] = true;  // none, or before the step (false alarm)
            else worst[k] = std::max(worst[k], firsts[k] - t_step);
          }
        }
        char cell[3][16];
        for (int k = 0; k < 3; ++k) {
          if (missed[k]) std::snprintf(cell[k], sizeof cell[k], "-");
          else std::snprintf(cell[k], sizeof cell[k], "%.2f", worst[k]);
        }
        std::printf("| %.0f | %s | %s | %s | %s | %s |\n", mag, d.name, hv ? "yes" : "no", cell[0], cell[1], cell[2]);
      }
    }
  }

  const double clean_s = quick ? 600.0 : 3600.0;
  std::printf("\n## 2. Clean walking, %.0f s per seed: events\n", clean_s);
  std::printf("| seed | heading | max deviation uT | disturbed | environment_changed | recalibration |\n");
  std::printf("|---:|---|---:|---:|---:|---:|\n");
  int total_changed = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    for (bool hv : {true, false}) {
      WalkConfig wc;
      wc.seed = static_cast<unsigned>(100 + seed);
      wc.heading_valid = hv;
      Walk walk(wc);
      const Counts c = run(walk, clean_s);
      total_changed += c.changed;
      std::printf("| %d | %s | %.2f | %d | %d | %d |\n", 100 + seed, hv ? "yes" : "no", c.max_deviation_uT,
                  c.disturbed, c.changed, c.recal);
    }
  }

  std::printf("\n## 3. Transients at t=30 s (every direction of table 1, %d seeds each): event counts\n", seeds);
  std::printf("| shape | duration s | amplitude uT | runs | runs with disturbed | environment_changed | recalibration |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|\n");
  int total_recal = 0, hann_changed = 0;
  for (Shape shape : {Shape::hann, Shape::box}) {
    for (double dur : {0.5, 1.0, 2.0, 2.9}) {
      for (double amp : {20.0, 35.0, 50.0}) {
        int runs = 0, dist_runs = 0, changed = 0, recal = 0;
        for (const Dir& d : dirs) {
          for (int seed = 1; seed <= seeds; ++seed) {
            WalkConfig wc;
            wc.seed = static_cast<unsigned>(200 + seed);
            Walk walk(wc);
            Disturbance dist;
            dist.start_s = 30.0;
            dist.duration_s = dur;
            dist.shape = shape;
            dist.vec_uT = amp * d.unit;
            dist.body_fixed = d.body;
            walk.disturbances.push_back(dist);
            const Counts c = run(walk, 40.0);
            ++runs;
            dist_runs += c.disturbed > 0 || c.changed > 0 ? 1 : 0;
            changed += c.changed;
            recal += c.recal;
          }
        }
        total_recal += recal;
        if (shape == Shape::hann) hann_changed += changed;
        std::printf("| %s | %.1f | %.0f | %d | %d | %d | %d |\n", shape == Shape::hann ? "hann (passing car)" : "box",
                    dur, amp, runs, dist_runs, changed, recal);
      }
    }
  }
  std::printf("\nsummary: clean-walk environment_changed events = %d; transient recalibration requests = %d; "
              "hann-transient environment_changed = %d\n",
              total_changed, total_recal, hann_changed);
  return 0;
}
