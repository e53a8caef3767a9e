// Environment-monitor benchmark: detection latency of persistent steps, false
// events over clean walking, and transients that must not request recalibration.
// Walks: simulate.hpp via bench/monitor_walk.hpp (50 Hz, random sensor errors,
// 0.3 µT noise, 1° heading / 0.5° tilt reference noise, residual calibration error).
//
// Usage: bench_monitor [--quick]   (--quick: 10 min instead of 1 h of clean walking)
#include "magcal/environment_monitor.hpp"
#include "monitor_walk.hpp"

#include <algorithm>
#include <chrono>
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
  double max_heading_deg{0};   ///< largest detection-window |heading residual| seen
  std::size_t samples{0};
};

Counts run(const MonitorWalk& w, double* seconds_in_update = nullptr) {
  const std::vector<MonitorSample<double>> samples = monitor_samples(w);
  EnvironmentMonitor<double> mon;
  Counts c;
  const auto t0 = std::chrono::steady_clock::now();
  for (const MonitorSample<double>& s : samples) {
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
    c.max_deviation_uT = std::max(c.max_deviation_uT, mon.current().deviation_uT);
    c.max_heading_deg = std::max(c.max_heading_deg, std::abs(mon.current().heading_diff_deg));
  }
  if (seconds_in_update)
    *seconds_in_update += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  c.samples = samples.size();
  return c;
}

struct Dir {
  const char* name;
  Eigen::Vector3d unit;
  bool body;
};

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const Eigen::Vector3d m = calgary_field_ned();
  const Eigen::Vector3d along = m.normalized();
  const Eigen::Vector3d horiz_perp = Eigen::Vector3d(-m.y(), m.x(), 0).normalized();
  const Eigen::Vector3d dip_perp = horiz_perp.cross(along).normalized();
  const std::vector<Dir> dirs = {
      {"along field (NED)", along, false},           {"against field (NED)", -along, false},
      {"north (NED)", Eigen::Vector3d(1, 0, 0), false}, {"east (NED)", Eigen::Vector3d(0, 1, 0), false},
      {"down (NED)", Eigen::Vector3d(0, 0, 1), false},  {"horiz. perp. (NED)", horiz_perp, false},
      {"dip-plane perp. (NED)", dip_perp, false},    {"body x (device)", Eigen::Vector3d(1, 0, 0), true},
      {"body y (device)", Eigen::Vector3d(0, 1, 0), true}, {"body z (device)", Eigen::Vector3d(0, 0, 1), true},
  };
  const int seeds = 5;
  const double t_step = 30.0;

  std::printf("# bench/bench_monitor%s: EnvironmentMonitor<double>, default MonitorConfig\n", quick ? " --quick" : "");
  std::printf("# walks: simulate.hpp (dangling walk unless stated), 50 Hz, sensor noise 0.3 uT, reference heading\n"
              "# noise 1 deg, tilt noise 0.5 deg, residual calibration error ~1 %% / 0.5 uT; Calgary field 55.1 uT\n\n");

  std::printf("## 1. Persistent steps at t=%.0f-%.2f s: latency after onset, worst of %d seeds (s); '-' = not in 10 s\n",
              t_step, t_step + 0.02 * (seeds - 1), seeds);
  std::printf("| step uT | direction | ref. heading | disturbed | environment_changed | recalibration |\n");
  std::printf("|---:|---|---|---:|---:|---:|\n");
  int missed_10 = 0, late_10 = 0, rows_10 = 0;
  for (double mag : {5.0, 10.0, 20.0}) {
    for (const Dir& d : dirs) {
      for (bool hv : {true, false}) {
        double worst[3] = {0, 0, 0};
        bool missed[3] = {false, false, false};
        for (int seed = 1; seed <= seeds; ++seed) {
          MonitorWalk w;
          w.duration_s = t_step + 10.0;
          w.heading_valid = hv;
          w.seed = static_cast<std::uint64_t>(seed);
          // Onsets spread over a block (30.00, 30.02, ... s) so that latencies include
          // the block phase.
          const double onset = t_step + 0.02 * (seed - 1);
          Disturbance dist;
          dist.t_start_s = onset;
          dist.field_uT = mag * d.unit;
          dist.in_body_frame = d.body;
          dist.persistent = true;
          w.disturbances.push_back(dist);
          const Counts c = run(w);
          const double firsts[3] = {c.first_disturbed_s, c.first_changed_s, c.first_recal_s};
          for (int k = 0; k < 3; ++k) {
            if (firsts[k] < onset) missed[k] = true;  // none, or before the step (a false alarm)
            else worst[k] = std::max(worst[k], firsts[k] - onset);
          }
        }
        char cell[3][16];
        for (int k = 0; k < 3; ++k) {
          if (missed[k]) std::snprintf(cell[k], sizeof cell[k], "-");
          else std::snprintf(cell[k], sizeof cell[k], "%.2f", worst[k]);
        }
        if (mag == 10.0 && hv) {
          ++rows_10;
          if (missed[1]) ++missed_10;
          else if (worst[1] > 2.0) ++late_10;
        }
        std::printf("| %.0f | %s | %s | %s | %s | %s |\n", mag, d.name, hv ? "yes" : "no", cell[0], cell[1], cell[2]);
      }
    }
  }

  const double clean_s = quick ? 600.0 : 3600.0;
  std::printf("\n## 2. Clean walking, %.0f s per run: events and largest detection-window deviation\n", clean_s);
  std::printf("| scenario | seed | ref. heading | max dev. uT | max heading dev. deg | disturbed | "
              "environment_changed | recalibration |\n|---|---:|---|---:|---:|---:|---:|---:|\n");
  int clean_changed = 0, clean_disturbed = 0;
  double update_s = 0;
  std::size_t update_n = 0;
  std::printf("(residual calibration error 0.3 %% unless stated; with 1 %% the windowed heading residual of some\n"
              "seeds reaches 6-8 deg: the monitor then flags disturbed, correctly, as that heading is off)\n");
  int clean_changed_stress = 0;
  for (double cal_error : {0.003, 0.01}) {
  for (Scenario sc : {Scenario::dangling, Scenario::handheld}) {
    for (int seed = 1; seed <= seeds; ++seed) {
      for (bool hv : {true, false}) {
        MonitorWalk w;
        w.cal_error = cal_error;
        w.scenario = sc;
        w.duration_s = clean_s;
        w.heading_valid = hv;
        w.seed = static_cast<std::uint64_t>(100 + seed);
        const Counts c = run(w, &update_s);
        update_n += c.samples;
        if (cal_error < 0.005) {
          clean_changed += c.changed;
          clean_disturbed += c.disturbed;
        } else {
          clean_changed_stress += c.changed;
        }
        std::printf("| %s%s | %d | %s | %.2f | %.2f | %d | %d | %d |\n", to_string(sc),
                    cal_error < 0.005 ? "" : ", cal. error 1 %", 100 + seed, hv ? "yes" : "no", c.max_deviation_uT,
                    c.max_heading_deg, c.disturbed, c.changed, c.recal);
      }
    }
  }
  }

  std::printf("\n## 3. Transients from t=30 s (each direction of table 1 x %d seeds): event counts\n", seeds);
  std::printf("| shape | duration s | amplitude uT | runs | runs with disturbed | environment_changed | "
              "recalibration |\n|---|---:|---:|---:|---:|---:|---:|\n");
  int transient_recal = 0, bump_changed = 0, bump_undetected = 0;
  for (bool bump : {true, false}) {
    for (double dur : {0.5, 1.0, 2.0, 2.9}) {
      for (double amp : {20.0, 35.0, 50.0}) {
        int runs = 0, dist_runs = 0, changed = 0, recal = 0;
        for (const Dir& d : dirs) {
          for (int seed = 1; seed <= seeds; ++seed) {
            MonitorWalk w;
            w.duration_s = 40.0;
            w.seed = static_cast<std::uint64_t>(200 + seed);
            if (bump) {
              w.bumps.push_back(Bump{30.0, dur, amp * d.unit, d.body});
            } else {
              Disturbance dist;
              dist.t_start_s = 30.0;
              dist.duration_s = dur;
              dist.field_uT = amp * d.unit;
              dist.in_body_frame = d.body;
              w.disturbances.push_back(dist);
            }
            const Counts c = run(w);
            ++runs;
            dist_runs += c.disturbed > 0 || c.changed > 0 ? 1 : 0;
            changed += c.changed;
            recal += c.recal;
          }
        }
        transient_recal += recal;
        if (bump) {
          bump_changed += changed;
          bump_undetected += runs - dist_runs;
        }
        std::printf("| %s | %.1f | %.0f | %d | %d | %d | %d |\n", bump ? "raised cosine (passing car)" : "box",
                    dur, amp, runs, dist_runs, changed, recal);
      }
    }
  }
  std::printf("\nsummary: 10 uT steps with reference heading: %d of %d directions missed, %d later than 2 s;\n"
              "clean walking (%d runs x %.0f s): environment_changed = %d, disturbed = %d"
              " (1 %% calibration error: environment_changed = %d);\n"
              "transients < 3 s: recalibration requests = %d; raised-cosine transients: environment_changed = %d,"
              " not flagged disturbed = %d;\n"
              "EnvironmentMonitor::update: %.0f ns per sample (clean runs)\n",
              missed_10, rows_10, late_10, 2 * 2 * seeds, clean_s, clean_changed, clean_disturbed, clean_changed_stress,
              transient_recal,
              bump_changed, bump_undetected, 1e9 * update_s / static_cast<double>(update_n ? update_n : 1));
  return 0;
}
