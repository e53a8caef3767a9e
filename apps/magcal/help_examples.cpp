#include "help_examples.hpp"

#include <CLI/CLI.hpp>

#include <map>

namespace magcal::cli {

const std::vector<std::string>& help_examples(const std::string& name) {
  static const std::map<std::string, std::vector<std::string>> examples = {
      {"field",
       {"magcal field --lat 51.08 --lon -114.13 --alt 1100 --date 2026-06-01",
        "magcal field --lat 51.08 --lon -114.13 --date 2026.5 --model igrf14 --format json",
        "magcal field --input points.csv -o field.csv --quiet"}},
      {"convert-model",
       {"magcal convert-model data/magnetic/raw/WMM2025.COF -o data/magnetic/wmm2025.wmm",
        "magcal convert-model data/magnetic/raw/IGRF14.shc -o data/magnetic/igrf14.wmm"}},
      {"simulate",
       {"magcal simulate --scenario dangling --seed 1 -o walk.csv --truth truth.json",
        "magcal simulate --scenario validation --seed 1 --lat 51.08 --lon -114.13 --date 2026-06-01 -o val.csv",
        "magcal simulate --scenario handheld --duration-s 120 --disturbance 60,20,15,0,0 -o disturbed.csv"}},
      {"calibrate",
       {"magcal calibrate data/samples/dangling_walk.csv -o params.json",
        "magcal calibrate walk.csv -o params.json --fit diagonal --report report.json --plot report.svg",
        "magcal calibrate walk.csv -o params.json --min-heading-span 45 --force --quiet"}},
      {"heading",
       {"magcal heading data/samples/dangling_walk.csv --params params.json -o trace.csv",
        "magcal heading val.csv --params params.json -o trace.csv --summary summary.json --plot trace.svg",
        "magcal heading val.csv --params params.json -o - --max-abs-pitch 60 --quiet"}},
      {"import",
       {"magcal import --preset px4 --ulog-prefix DIR/sample_log_small -o walk.csv",
        "magcal import --preset broad broad_02_undisturbed_slow_rotation_B.csv -o broad02.csv",
        "magcal import --mag mag.csv --attitude rv.csv --mag-columns t=ts,x=mx,y=my,z=mz "
        "--attitude-columns t=ts,qw=w,qx=x,qy=y,qz=z --time-unit ns --attitude-frame enu "
        "--lat 51.08 --lon -114.13 --date 2026-06-01 -o phone.csv"}},
      {"monitor",
       {"magcal monitor walk.csv -o events.jsonl --trace trace.csv",
        "magcal monitor walk.csv --params initial.json -o events.jsonl --quiet",
        "tail -f live.csv | magcal monitor - -o events.jsonl"}},
  };
  static const std::vector<std::string> none;
  const auto it = examples.find(name);
  return it == examples.end() ? none : it->second;
}

void add_help_examples(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    const std::vector<std::string>& ex = help_examples(sub->get_name());
    if (ex.empty()) continue;
    std::string footer = "Examples:\n";
    for (const std::string& line : ex) footer += "  " + line + "\n";
    sub->footer(footer);
  }
}

}  // namespace magcal::cli
