#pragma once
/// @file status.hpp
/// @brief Result status of the core math: the math never throws (it builds with
/// -fno-exceptions); it returns a Status and a human-readable reason instead.

namespace magcal {

/// Why a computation did or did not produce a usable result.
enum class Status {
  ok,                     ///< result is valid
  too_few_samples,        ///< fewer samples than unknowns (or than the configured minimum)
  rank_deficient,         ///< the data does not determine all unknowns
  insufficient_coverage,  ///< attitude coverage below the configured thresholds
  invalid_input,          ///< NaN/Inf or otherwise unusable input
  not_converged,          ///< an iterative method did not converge
  check_failed,           ///< a quality check rejected the result
};

/// Stable lower-case name of a status, e.g. "rank_deficient" (for JSON and logs).
inline const char* to_string(Status s) {
  switch (s) {
    case Status::ok: return "ok";
    case Status::too_few_samples: return "too_few_samples";
    case Status::rank_deficient: return "rank_deficient";
    case Status::insufficient_coverage: return "insufficient_coverage";
    case Status::invalid_input: return "invalid_input";
    case Status::not_converged: return "not_converged";
    case Status::check_failed: return "check_failed";
  }
  return "unknown";
}

}  // namespace magcal
