// Runs the built `magcal` on a real phone recording (../shared/data/real/inria-phones, issue 13):
// calibrate with default flags on one recording, evaluate the heading on another recording of the
// same phone made the same day. The whole protocol, over every phone and recording, is
// bench/real_phones.py (docs/accuracy.md, "Real phones (Inria benchmark)").
#include "cli_support.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace fs = std::filesystem;

#ifdef MAGCAL_CLI

using magcal::test::fresh_dir;
using magcal::test::run_cli;
using magcal::test::slurp;

TEST_CASE("magcal calibrate: a real Nexus 5 recording (AR) calibrates with default flags, heading on texting",
          "[cli][real]") {
  MAGCAL_REQUIRE_SHARED();
  const fs::path data = magcal::test::shared_dir() / "data/real/inria-phones";
  const fs::path cal = data / "Thibaud_Nexus5_NoDist_AR.csv", val = data / "Thibaud_Nexus5_NoDist_Texting.csv";
  if (!fs::exists(cal) || !fs::exists(val)) {
    WARN("SKIPPED: " << data.string() << " lacks the Nexus 5 AR/Texting recordings");
    return;
  }
  const fs::path d = fresh_dir("cli-real-phones");
  // The Inria hall and the day of both recordings (trials.json: place, date_iso). Default flags
  // otherwise: no --model (a 2016 date must select a model that covers it), no --mag-unit (the
  // phone's ~420 µT of hard iron is not a unit mistake), no --force.
  const std::string site = " --lat 45.218 --lon 5.807 --alt 220 --date 2016-05-31";
  const auto c = run_cli("calibrate '" + cal.string() + "' -o '" + (d / "p.json").string() + "' --quiet" + site);
  INFO("calibrate stderr: " << c.err);
  REQUIRE(c.code == 0);
  const auto p = nlohmann::json::parse(slurp(d / "p.json"));
  CHECK(p["passed"].get<bool>());

  const auto h = run_cli("heading '" + val.string() + "' --params '" + (d / "p.json").string() + "' -o '" +
                         (d / "trace.csv").string() + "' --summary '" + (d / "summary.json").string() + "' --quiet" + site);
  INFO("heading stderr: " << h.err);
  REQUIRE(h.code == 0);
  const auto s = nlohmann::json::parse(slurp(d / "summary.json"));
  const double mean_deg = s["calibrated"]["mean_abs_deg"].get<double>();
  INFO("mean |heading error| on the texting recording: " << mean_deg << " deg");
  // Bound: the phone's own calibration (Android's online hard-iron estimate, os_bias_* columns)
  // gives 4.57° mean on this texting recording (bench/real_phones.py --detail); the target
  // is "at or below the phone OS", so 4.6°. For scale: the hall's floor (an affine fit on the
  // texting recording itself) is 2.86°, and magcal forced through today's checks gives 4.46°.
  CHECK(mean_deg <= 4.6);
  CHECK(s["calibrated"]["samples"].get<long>() > 5000);  // every row of the 5885 has a reference
}

#endif  // MAGCAL_CLI
