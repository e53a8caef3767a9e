// Uses the full library, including the reference-field wrapper (GeographicLib).
#include <magcal/magcal.hpp>

#include <cstdio>

int main() {
  using namespace magcal;
  const Vector3<double> ned(16.3, 0.0, 52.6);
  const Vector3<double> b = rotation_ned_to_body(deg_to_rad(30.0), 0.1, -0.2) * ned;
  const double psi = rad_to_deg(heading_from_field(b, 0.1, -0.2, 0.0));
  std::printf("heading %.6f\n", psi);
  return std::abs(psi - 30.0) < 1e-9 ? 0 : 1;
}
