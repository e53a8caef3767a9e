#include "commands.hpp"

#include "cmd_calibrate.hpp"
#include "cmd_convert_model.hpp"
#include "cmd_field.hpp"
#include "cmd_heading.hpp"
#include "cmd_import.hpp"
#include "cmd_monitor.hpp"
#include "cmd_simulate.hpp"
#include "help_examples.hpp"

namespace magcal::cli {

void setup_commands(CLI::App& app) {
  setup_field(app);
  setup_convert_model(app);
  setup_simulate(app);
  setup_calibrate(app);
  setup_heading(app);
  setup_import(app);
  setup_monitor(app);
  add_help_examples(app);  // after every setup_x: the "Examples:" footers
}

}  // namespace magcal::cli
