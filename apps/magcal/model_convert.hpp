#pragma once
// Conversion of published geomagnetic coefficient files into GeographicLib's
// magnetic model format (NAME.wmm text + NAME.wmm.cof binary), see
// https://geographiclib.sourceforge.io/C++/doc/magnetic.html#magneticformat.
//
// Inputs:
//  - NOAA WMM ".COF": header "epoch name MM/DD/YYYY", rows "n m g h gdot hdot"
//    (nT, nT/yr), end marker line of 9s. One model at the epoch + a rate set.
//  - IAGA ".shc" (IGRF): '#' comments, a parameter line "nmin nmax ntimes
//    order nsteps tstart tend", a line of ntimes epochs, then rows "n m v_1..v_ntimes"
//    (m < 0: h_n^|m|). Piecewise linear in time (order 2). The first ntimes − 1
//    columns become GeographicLib models; the last column becomes the rate set
//    (v_last − v_prev)/(t_last − t_prev). For IGRF-14 this is exactly the
//    predictive secular variation (the 2030 column is 2025 + 5·SV), and in
//    general it reproduces the .shc's linear interpolation at every time.
//
// Coefficients are copied unscaled: GeographicLib's Schmidt normalisation and
// sign convention (B = −a∇V, no Condon–Shortley phase) are the geomagnetic
// ones, so C_nm = g_n^m, S_nm = h_n^m, C_00 = 0. Each set is stored with the
// highest degree that has a non-zero coefficient (IGRF before 2000: degree 10).
//
// Output is a pure function of the input bytes and the options (no clock), so
// converting again gives byte-identical files.
#include <optional>
#include <string>
#include <vector>

namespace magcal::cli {

/// One spherical-harmonic coefficient set, Schmidt semi-normalised, in nT
/// (or nT/yr for a rate set). Index of (n, m) is n(n+1)/2 + m, 0 ≤ m ≤ n ≤ degree.
struct CoefficientSet {
  int degree{0};
  std::vector<double> g;  ///< cosine coefficients g_n^m
  std::vector<double> h;  ///< sine coefficients h_n^m (0 for m = 0)
  static std::size_t index(int n, int m) { return static_cast<std::size_t>(n * (n + 1) / 2 + m); }
};

/// A model ready to be written in GeographicLib's format.
struct ConvertedModel {
  std::string name;           ///< e.g. "wmm2025"; the output file stem
  std::string id;             ///< 8 printable characters, first bytes of the .wmm.cof
  std::string description;
  std::string url;
  std::string publisher;
  std::string release_date;   ///< YYYY-MM-DD, or empty (line left out)
  std::string source_file;    ///< base name of the input, for the comment in the .wmm
  std::string source_format;  ///< "NOAA COF" or "IAGA SHC"
  double radius_m{6371200.0};
  double epoch{0};            ///< decimal year of models[0]
  double delta_epoch{1};      ///< years between models
  double min_time{0}, max_time{0};          ///< validity, decimal years
  double min_height_m{0}, max_height_m{0};  ///< validity, m above the WGS84 ellipsoid
  std::vector<CoefficientSet> models;       ///< at epoch + i·delta_epoch
  CoefficientSet rate;                      ///< nT/yr, applies after the last model
};

enum class SourceFormat { automatic, cof, shc };

/// Options of a conversion; unset values take the input's or the format's default.
struct ConvertOptions {
  std::string name;                    ///< required: model name (file stem)
  SourceFormat format{SourceFormat::automatic};  ///< automatic: by extension .cof / .shc
  std::string release_date;            ///< overrides the input's (YYYY-MM-DD)
  std::string description, url, publisher;
  std::optional<double> min_height_m;  ///< default: COF −1000, SHC −1000
  std::optional<double> max_height_m;  ///< default: COF 850000 (WMM2025 report), SHC 600000 (as GeographicLib's igrf files)
};

/// Reads and validates a source file (all (n, m) present once, numbers finite).
/// @throws InputError(file, line, column, what) on malformed or truncated input;
///   CliError(exit_io) if the file cannot be opened.
ConvertedModel read_model_source(const std::string& path, const ConvertOptions& options);

/// The 8-character ID derived from a name: upper case, padded with '-' to 7
/// characters, then 'A' ("wmm2025" → "WMM2025A", "igrf14" → "IGRF14-A").
std::string model_id_from_name(const std::string& name);

/// The text of NAME.wmm.
std::string wmm_text(const ConvertedModel& model);

/// The bytes of NAME.wmm.cof (little endian int32 and IEEE doubles).
std::string cof_bytes(const ConvertedModel& model);

/// Writes @p wmm_path and @p wmm_path + ".cof", each atomically.
/// @throws CliError(exit_io) on write failure.
void write_geographiclib_model(const ConvertedModel& model, const std::string& wmm_path);

}  // namespace magcal::cli
