#include "commands.hpp"

#include "cmd_calibrate.hpp"
#include "cmd_convert_model.hpp"
#include "cmd_field.hpp"
#include "cmd_heading.hpp"
#include "cmd_import.hpp"
#include "cmd_monitor.hpp"
#include "cmd_simulate.hpp"
#include "errors.hpp"
#include "help_examples.hpp"
#include "log_reader.hpp"

#include <CLI/CLI.hpp>

#include <magcal/version.hpp>

#include <filesystem>
#include <memory>
#include <system_error>
#include <vector>

namespace magcal::cli {

namespace {

/// An input option whose CLI11 existence validator was turned off, and what it needs.
struct DeferredCheck {
  const CLI::Option* option;
  enum Kind { path, file, directory } kind;
};

/// The descriptions CLI11 2.x gives its existence validators (Validators.hpp).
bool existence_kind(const std::string& description, DeferredCheck::Kind& kind) {
  if (description == "PATH(existing)") kind = DeferredCheck::path;
  else if (description == "FILE") kind = DeferredCheck::file;
  else if (description == "DIR") kind = DeferredCheck::directory;
  else return false;
  return true;
}

/// Turns off the existence validators of every subcommand's options and checks
/// the same after the parse (the main app's parse-complete callback runs after
/// CLI11's unknown-option check and before the subcommand's callback).
void defer_existence_checks(CLI::App& app) {
  auto checks = std::make_shared<std::vector<DeferredCheck>>();
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    for (CLI::Option* opt : sub->get_options()) {
      // CLI11 2.1 has no validator count: get_validator(i) throws past the end.
      for (int i = 0;; ++i) {
        CLI::Validator* v = nullptr;
        try {
          v = opt->get_validator(i);
        } catch (const CLI::OptionNotFound&) {
          break;
        }
        DeferredCheck::Kind kind;
        if (existence_kind(v->get_description(), kind)) {
          // A no-op rather than inactive: an inactive validator drops its
          // description (PATH(existing), FILE) from --help.
          v->operation([](std::string&) { return std::string(); });
          checks->push_back({opt, kind});
        }
      }
    }
  app.parse_complete_callback([checks]() {
    namespace fs = std::filesystem;
    for (const DeferredCheck& c : *checks)
      for (const std::string& p : c.option->results()) {
        std::error_code ec;
        const fs::file_status st = fs::status(p, ec);
        if (!fs::exists(st)) throw InputError(p, 0, 0, "no such file or directory");
        if (c.kind == DeferredCheck::file && fs::is_directory(st))
          throw InputError(p, 0, 0, "is a directory, expected a file");
        if (c.kind == DeferredCheck::directory && !fs::is_directory(st))
          throw InputError(p, 0, 0, "is not a directory");
      }
  });
}

/// The subcommand the command line selected, or nullptr.
const CLI::App* selected(const CLI::App& app) {
  const std::vector<const CLI::App*> subs = app.get_subcommands([](const CLI::App* s) { return s->parsed(); });
  return subs.empty() ? nullptr : subs.front();
}

/// An option word: "-x" or "--xyz", not "-" (stdin) or a negative number.
bool looks_like_option(const std::string& w) {
  return w.size() >= 2 && w[0] == '-' && !(w[1] >= '0' && w[1] <= '9') && w[1] != '.';
}

/// " (did you mean 'X'?)" for the closest of `names` within 2 edits of `word`, else "".
std::string closest(const std::string& word, const std::vector<std::string>& names) {
  std::string best;
  std::size_t best_d = 3;
  for (const std::string& n : names) {
    const std::size_t d = edit_distance(word, n);
    if (d < best_d) {
      best_d = d;
      best = n;
    }
  }
  return best.empty() ? std::string() : " (did you mean '" + best + "'?)";
}

/// The suggestion for a mistyped long option of `app`.
std::string option_suggestion(const CLI::App& app, const std::string& word) {
  if (word.rfind("--", 0) != 0) return {};
  std::vector<std::string> names;
  for (const CLI::Option* opt : app.get_options())
    for (const std::string& l : opt->get_lnames()) names.push_back("--" + l);
  return closest(word, names);
}

/// The suggestion for a mistyped subcommand of `app`.
std::string subcommand_suggestion(const CLI::App& app, const std::string& word) {
  std::vector<std::string> names;
  for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; })) names.push_back(s->get_name());
  return closest(word, names);
}

}  // namespace

void setup_commands(CLI::App& app) {
  setup_field(app);
  setup_convert_model(app);
  setup_simulate(app);
  setup_calibrate(app);
  setup_heading(app);
  setup_import(app);
  setup_monitor(app);
  add_help_examples(app);  // after every setup_x: the "Examples:" footers
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    sub->set_version_flag("--version", std::string("magcal ") + MAGCAL_VERSION);
  defer_existence_checks(app);
}

std::string parse_error_message(const CLI::App& app, const CLI::ParseError& e) {
  // Words CLI11 could not place, whatever error it stopped at: a mistyped
  // option explains the rest ("--fitt affine" also makes "affine" a log, and
  // "log is required" may follow from a mistyped subcommand).
  const CLI::App* sub = selected(app);
  std::string msg;
  for (const std::string& w : app.remaining(true)) {
    const std::string word = w.substr(0, w.find('='));
    msg += msg.empty() ? "" : "; ";
    if (looks_like_option(word))
      msg += "unknown option '" + word + "'" + option_suggestion(sub != nullptr ? *sub : app, word);
    else if (sub == nullptr) {
      msg += "unknown subcommand '" + w + "'" + subcommand_suggestion(app, w);
      break;  // the words after it were meant for it
    } else
      msg += "unexpected argument '" + w + "'";
  }
  return msg.empty() ? std::string(e.what()) : msg;
}

std::string parse_error_hint(const CLI::App& app) {
  const CLI::App* sub = selected(app);
  if (sub == nullptr) return "run 'magcal --help' for the subcommands";
  return "run 'magcal " + sub->get_name() + " --help' for its usage";
}

}  // namespace magcal::cli
