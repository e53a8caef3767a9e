#include "cmd_convert_model.hpp"

#include "errors.hpp"

#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>
#include <memory>

namespace magcal::cli {

void setup_convert_model(CLI::App& app) {
  auto opt = std::make_shared<ConvertModelOptions>();
  CLI::App* sub = app.add_subcommand(
      "convert-model",
      "Convert a NOAA WMM .COF or IAGA IGRF .shc coefficient file into GeographicLib's\n"
      "NAME.wmm + NAME.wmm.cof. Deterministic: converting again gives identical bytes.");
  sub->add_option("input", opt->input, "WMM .COF or IGRF .shc file")->required()->check(CLI::ExistingFile);
  sub->add_option("-o,--output", opt->output, "output NAME.wmm (NAME.wmm.cof is written next to it)")->required();
  sub->add_option("--format", opt->format, "input format (default: from the extension)")
      ->check(CLI::IsMember({"auto", "cof", "shc"}));
  sub->add_option("--name", opt->convert.name, "model name (default: the output's stem)");
  sub->add_option("--release-date", opt->convert.release_date,
                  "ReleaseDate (YYYY-MM-DD); default: from the input (WMM header), else left out");
  sub->add_option("--description", opt->convert.description, "Description (default: from the input)");
  sub->add_option("--url", opt->convert.url, "URL (default: per format)");
  sub->add_option("--publisher", opt->convert.publisher, "Publisher (default: per format)");
  sub->add_option("--min-height-m", opt->convert.min_height_m,
                  "MinHeight above the WGS84 ellipsoid, m (default -1000)");
  sub->add_option("--max-height-m", opt->convert.max_height_m,
                  "MaxHeight, m (default: WMM 850000, IGRF 600000)");
  sub->callback([opt]() { run_convert_model(*opt); });
}

void run_convert_model(const ConvertModelOptions& options) {
  namespace fs = std::filesystem;
  ConvertOptions c = options.convert;
  const fs::path out(options.output);
  if (out.extension() != ".wmm") throw CliError(exit_usage, "--output must end in .wmm, got " + options.output);
  if (c.name.empty()) c.name = out.stem().string();
  c.format = options.format == "cof" ? SourceFormat::cof
             : options.format == "shc" ? SourceFormat::shc
                                       : SourceFormat::automatic;
  if (!c.release_date.empty()) {
    int y = 0, mo = 0, d = 0;
    char tail = 0;
    if (c.release_date.size() != 10 ||
        std::sscanf(c.release_date.c_str(), "%4d-%2d-%2d%c", &y, &mo, &d, &tail) != 3 || mo < 1 || mo > 12 ||
        d < 1 || d > 31)
      throw CliError(exit_usage, "--release-date must be YYYY-MM-DD, got '" + c.release_date + "'");
  }
  const ConvertedModel model = read_model_source(options.input, c);
  write_geographiclib_model(model, options.output);
  std::cout << "wrote " << options.output << " and " << options.output << ".cof (" << model.models.size()
            << " model(s) from " << model.epoch << ", degree " << model.models.back().degree << ", valid "
            << model.min_time << "–" << model.max_time << ")\n";
}

}  // namespace magcal::cli
