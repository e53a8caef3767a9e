// magcal::precompiled: the float instances of the quality checks and the batch
// verdict. See include/magcal/precompiled.hpp: compiled with MAGCAL_PRECOMPILED, so
// the other instances stay extern here and each is compiled exactly once.
#include "magcal/calibrate.hpp"
#include "magcal/quality.hpp"

namespace magcal {
MAGCAL_QUALITY_INSTANCES(, float)
MAGCAL_CALIBRATE_INSTANCES(, float)
}  // namespace magcal
