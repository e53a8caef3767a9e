#pragma once
/// @file reference_field.hpp
/// @brief The earth's reference magnetic field (WMM, IGRF) in NED, via GeographicLib.
///
/// The only magcal header that includes GeographicLib. Double precision; callers
/// that work in float cast at the boundary. Unlike the core math, this wrapper
/// throws, and only one type: ReferenceFieldError, whose message names the model
/// (and, when loading, every directory searched).
///
/// Frames: the field is returned in the local NED frame of frames.hpp (north,
/// east, down, at the geodetic position on WGS84). GeographicLib's MagneticModel
/// returns (east, north, up); the conversion is (N, E, D) = (By, Bx, −Bz).
///
/// Validity: the model's MinTime/MaxTime/MinHeight/MaxHeight are reported in every
/// FieldValue (time_in_range, height_in_range); evaluation outside them still
/// returns the model's extrapolation, and the caller decides (the CLI refuses
/// unless --allow-extrapolation).

#include <GeographicLib/MagneticModel.hpp>

#include <Eigen/Core>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace magcal {

/// The one exception type of the reference-field wrapper. Its message names the
/// model and, for load failures, every directory searched.
struct ReferenceFieldError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The model field at one point and time. All field values in nT, angles in degrees,
/// rates per (decimal) year.
struct FieldValue {
  Eigen::Vector3d ned_nT{Eigen::Vector3d::Zero()};                ///< north, east, down (nT)
  Eigen::Vector3d ned_rate_nT_per_year{Eigen::Vector3d::Zero()};  ///< d/dt of ned_nT (nT/yr)
  double horizontal_nT{0};     ///< H = √(N² + E²)
  double total_nT{0};          ///< F = |B|
  double declination_deg{0};   ///< D = atan2(E, N), positive east of true north
  double inclination_deg{0};   ///< I = atan2(D, H), positive down
  double horizontal_rate_nT_per_year{0};    ///< dH/dt (nT/yr)
  double total_rate_nT_per_year{0};         ///< dF/dt (nT/yr)
  double declination_rate_deg_per_year{0};  ///< dD/dt (deg/yr)
  double inclination_rate_deg_per_year{0};  ///< dI/dt (deg/yr)
  bool time_in_range{false};    ///< min_year() ≤ t ≤ max_year()
  bool height_in_range{false};  ///< min_height_m() ≤ h ≤ max_height_m()

  /// North, east, down in µT, the unit of Sample::field_ned_uT (ned_nT / 1000).
  Eigen::Vector3d ned_uT() const { return ned_nT / 1000.0; }
  double total_uT() const { return total_nT / 1000.0; }  ///< F in µT
};

/// A loaded magnetic model (GeographicLib NAME.wmm + NAME.wmm.cof). Cheap to copy
/// (the coefficients are shared, immutable); evaluate() is const and thread-safe.
class ReferenceField {
 public:
  /// Loads a model.
  /// @param name_or_path a model name such as "wmm2025" or "igrf14", looked up as
  ///   DIR/NAME.wmm in @p dirs in order (the first directory that has the file
  ///   wins); or a path to a .wmm file (anything containing '/' or ending in ".wmm"),
  ///   loaded as is, @p dirs unused.
  /// @param dirs directories to search, in order (no environment lookups here).
  /// @throws ReferenceFieldError if the name is empty, no directory has the model,
  ///   or the file is unreadable, corrupt or truncated (GeographicLib's reason is
  ///   included), or it lacks MinTime/MaxTime/MinHeight/MaxHeight. The message names
  ///   the model and lists every directory searched.
  static ReferenceField load(const std::string& name_or_path, const std::vector<std::string>& dirs) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const bool is_path = name_or_path.find('/') != std::string::npos ||
                         (name_or_path.size() > 4 && name_or_path.compare(name_or_path.size() - 4, 4, ".wmm") == 0);
    if (name_or_path.empty()) throw ReferenceFieldError("magnetic model: empty model name" + searched(dirs));
    if (is_path) {
      const fs::path p(name_or_path);
      if (p.extension() != ".wmm")
        throw ReferenceFieldError("magnetic model '" + name_or_path + "': a model path must name a .wmm file");
      if (!fs::is_regular_file(p, ec))
        throw ReferenceFieldError("magnetic model '" + name_or_path + "': no such file");
      const std::string dir = p.has_parent_path() ? p.parent_path().string() : std::string(".");
      return open(p.stem().string(), dir, name_or_path, "");
    }
    for (const auto& d : dirs) {
      const fs::path file = fs::path(d) / (name_or_path + ".wmm");
      if (fs::is_regular_file(file, ec)) return open(name_or_path, d, file.string(), searched(dirs));
    }
    throw ReferenceFieldError("magnetic model '" + name_or_path + "' not found (looked for " + name_or_path +
                              ".wmm" + searched(dirs) + ")");
  }

  /// Evaluates the model.
  /// @param decimal_year time (see date.hpp), e.g. 2025.5
  /// @param lat_deg geodetic latitude (WGS84), −90..90
  /// @param lon_deg longitude, east positive (any value; ±180 and 0..360 both work)
  /// @param height_m height above the WGS84 ellipsoid (not above mean sea level)
  /// @return the field in NED and its derived quantities; time_in_range /
  ///   height_in_range tell whether the point is inside the model's validity.
  /// @throws ReferenceFieldError if latitude is outside [−90, 90] or any input is
  ///   not finite (the message names the model).
  FieldValue evaluate(double decimal_year, double lat_deg, double lon_deg, double height_m) const {
    if (!(lat_deg >= -90.0 && lat_deg <= 90.0))
      throw ReferenceFieldError("magnetic model '" + name_ + "': latitude " + num(lat_deg) +
                                " deg is outside [-90, 90]");
    if (!std::isfinite(decimal_year) || !std::isfinite(lon_deg) || !std::isfinite(height_m))
      throw ReferenceFieldError("magnetic model '" + name_ + "': time, longitude and height must be finite");
    double bx = 0, by = 0, bz = 0, bxt = 0, byt = 0, bzt = 0;
    (*model_)(decimal_year, lat_deg, lon_deg, height_m, bx, by, bz, bxt, byt, bzt);
    FieldValue v;
    v.ned_nT = Eigen::Vector3d(by, bx, -bz);
    v.ned_rate_nT_per_year = Eigen::Vector3d(byt, bxt, -bzt);
    GeographicLib::MagneticModel::FieldComponents(bx, by, bz, bxt, byt, bzt, v.horizontal_nT, v.total_nT,
                                                  v.declination_deg, v.inclination_deg,
                                                  v.horizontal_rate_nT_per_year, v.total_rate_nT_per_year,
                                                  v.declination_rate_deg_per_year,
                                                  v.inclination_rate_deg_per_year);
    v.time_in_range = time_in_range(decimal_year);
    v.height_in_range = height_in_range(height_m);
    return v;
  }

  /// True if min_year() ≤ @p decimal_year ≤ max_year().
  bool time_in_range(double decimal_year) const { return decimal_year >= min_year_ && decimal_year <= max_year_; }
  /// True if min_height_m() ≤ @p height_m ≤ max_height_m().
  bool height_in_range(double height_m) const { return height_m >= min_height_m_ && height_m <= max_height_m_; }

  /// The model name (NAME of NAME.wmm).
  const std::string& name() const { return name_; }
  /// The model's Description line (may be empty).
  std::string description() const { return model_->Description(); }
  /// The model's ReleaseDate line (may be empty).
  std::string release_date() const { return model_->DateTime(); }
  /// The full path of the loaded .wmm file.
  const std::string& file() const { return file_; }
  /// Validity in decimal years (the model's MinTime, MaxTime).
  double min_year() const { return min_year_; }
  double max_year() const { return max_year_; }  ///< end of validity (decimal year, MaxTime)
  /// Validity in m above the WGS84 ellipsoid (MinHeight, MaxHeight).
  double min_height_m() const { return min_height_m_; }
  double max_height_m() const { return max_height_m_; }  ///< highest valid height (m, MaxHeight)
  /// Maximum spherical-harmonic degree of the model.
  int degree() const { return model_->Degree(); }

 private:
  ReferenceField() = default;

  static std::string searched(const std::vector<std::string>& dirs) {
    if (dirs.empty()) return "; no model directories given";
    std::string s = "; searched: ";
    for (std::size_t i = 0; i < dirs.size(); ++i) s += (i ? ", " : "") + dirs[i];
    return s;
  }
  static std::string num(double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", x);
    return buf;
  }

  static ReferenceField open(const std::string& name, const std::string& dir, const std::string& file,
                             const std::string& searched_text) {
    ReferenceField f;
    try {
      f.model_ = std::make_shared<const GeographicLib::MagneticModel>(name, dir);
    } catch (const std::exception& e) {
      throw ReferenceFieldError("magnetic model '" + name + "': cannot load " + file + ": " + e.what() +
                                searched_text);
    }
    f.name_ = name;
    f.file_ = file;
    f.min_year_ = f.model_->MinTime();
    f.max_year_ = f.model_->MaxTime();
    f.min_height_m_ = f.model_->MinHeight();
    f.max_height_m_ = f.model_->MaxHeight();
    if (!std::isfinite(f.min_year_) || !std::isfinite(f.max_year_) || !std::isfinite(f.min_height_m_) ||
        !std::isfinite(f.max_height_m_) || !(f.min_year_ <= f.max_year_) || !(f.min_height_m_ <= f.max_height_m_))
      throw ReferenceFieldError("magnetic model '" + name + "': " + file +
                                " lacks a valid MinTime/MaxTime/MinHeight/MaxHeight" + searched_text);
    // A final sanity check: a surface field that is not finite means a broken file.
    double bx = 0, by = 0, bz = 0;
    (*f.model_)(f.min_year_, 0.0, 0.0, 0.0, bx, by, bz);
    if (!std::isfinite(bx) || !std::isfinite(by) || !std::isfinite(bz))
      throw ReferenceFieldError("magnetic model '" + name + "': " + file + " gives a non-finite field" +
                                searched_text);
    return f;
  }

  std::shared_ptr<const GeographicLib::MagneticModel> model_;
  std::string name_;
  std::string file_;
  double min_year_{0}, max_year_{0}, min_height_m_{0}, max_height_m_{0};
};

}  // namespace magcal
