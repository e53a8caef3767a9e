#pragma once
/// @file precompiled.hpp
/// @brief Optional precompiled float and double instances of the heavy templates.
///
/// magcal is header-only: every template is defined in its header and can be
/// instantiated for any scalar. Instantiating the fit, the quality checks and
/// the online calibrator costs most of a translation unit's compile time, so the
/// library also offers them compiled once for float and double: link the CMake
/// target magcal::precompiled (it defines MAGCAL_PRECOMPILED), and each header
/// declares its float and double instances `extern`, so the compiler takes them
/// from the library instead of instantiating them in every file. Without
/// MAGCAL_PRECOMPILED nothing changes. Measured effect: docs/performance.md.
///
/// Each heavy header defines MAGCAL_<NAME>_INSTANCES(EXTERN, S), the explicit
/// instantiations of its templates for the scalar S, and calls
/// MAGCAL_EXTERN_INSTANCES on it; src/{fit,verdict,online}_{float,double}.cpp define them.
#ifdef MAGCAL_PRECOMPILED
/// Declares LIST's float and double instances extern (MAGCAL_PRECOMPILED only).
#define MAGCAL_EXTERN_INSTANCES(LIST) LIST(extern, float) LIST(extern, double)
#else
/// Declares nothing: without MAGCAL_PRECOMPILED every file instantiates what it uses.
#define MAGCAL_EXTERN_INSTANCES(LIST)
#endif
