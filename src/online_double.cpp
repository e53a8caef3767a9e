// magcal::precompiled: the double instances of the environment monitor, the online
// calibrator and the time-offset estimate. See include/magcal/precompiled.hpp:
// compiled with MAGCAL_PRECOMPILED, so the other instances stay extern here.
#include "magcal/environment_monitor.hpp"
#include "magcal/online_calibrator.hpp"
#include "magcal/time_offset.hpp"

namespace magcal {
MAGCAL_ENVIRONMENT_MONITOR_INSTANCES(, double)
MAGCAL_ONLINE_CALIBRATOR_INSTANCES(, double)
MAGCAL_TIME_OFFSET_INSTANCES(, double)
}  // namespace magcal
