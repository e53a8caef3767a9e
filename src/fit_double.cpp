// magcal::precompiled: the double instances of the calibration fit (streaming and
// batch). See include/magcal/precompiled.hpp: compiled with MAGCAL_PRECOMPILED, so
// the other instances stay extern here and each is compiled exactly once.
#include "magcal/calibration_accumulator.hpp"
#include "magcal/robust_fit.hpp"

namespace magcal {
MAGCAL_LSQ_SOLVER_INSTANCES(, double)
MAGCAL_CALIBRATION_ACCUMULATOR_INSTANCES(, double)
MAGCAL_ROBUST_FIT_INSTANCES(, double)
}  // namespace magcal
