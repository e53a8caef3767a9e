#pragma once
/// @file magcal.hpp
/// @brief Umbrella header: includes every magcal header (nothing else).
#include "magcal/frames.hpp"
#include "magcal/heading.hpp"
#include "magcal/status.hpp"
#include "magcal/sample.hpp"
#include "magcal/calibration.hpp"
#include "magcal/date.hpp"
#include "magcal/lsq_solver.hpp"
#include "magcal/coverage.hpp"
#include "magcal/calibration_fit.hpp"
#include "magcal/reference_field.hpp"
#include "magcal/field_cache.hpp"
#include "magcal/simulate.hpp"
#include "magcal/quality.hpp"
#include "magcal/environment_monitor.hpp"
#include "magcal/stream_merge.hpp"
#include "magcal/online_calibrator.hpp"
