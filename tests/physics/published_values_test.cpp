// volpath against published radiative-transfer values (tests/data/reference/):
// van de Hulst (1980), table 12 — a slab of albedo 0.8 and optical thickness
// 2, isotropic scattering, index-matched (n = 1), under a directional light
// of irradiance E at cosine mu0, viewed at cosine mu = 0.5. The reflected
// radiance is R mu0 E / pi (R = pi x BRDF); the diffusely transmitted one
// T mu0 E / pi. The table's five digits add nothing to the tolerance, which
// is the render's standard error (4 sigma).
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "tests/physics/render_helpers.h"

namespace haze::test {
namespace {

struct VdhRow {
  double mu0, r, t;  // t < 0: not tabulated
};

std::vector<VdhRow> ReadVanDeHulst() {
  std::ifstream in(std::string(HAZE_SOURCE_DIR) + "/tests/data/reference/radiance_vdh.tsv");
  std::vector<VdhRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string mu0, r, t;
    ss >> mu0 >> r >> t;
    rows.push_back({std::stod(mu0), std::stod(r), t == "-" ? -1.0 : std::stod(t)});
  }
  return rows;
}

// Slab between y = -1 and y = 1 (sigma_t = 1: optical thickness 2), wide
// enough (+-40 mean free paths) that its edges do not matter; the camera
// looks at the centre from 60 degrees off the normal (mu = 0.5), from above
// (reflection) or below (transmission); the light comes from above at mu0,
// in the plane opposite the camera (the azimuth does not matter for
// isotropic scattering).
std::string VdhSlab(double mu0, bool from_below, double irradiance) {
  const double view = std::acos(0.5);
  const double ey = (from_below ? -1.0 : 1.0) * 5.0 * std::cos(view);
  const double ex = 5.0 * std::sin(view);
  const double sin0 = std::sqrt(1.0 - mu0 * mu0);
  std::ostringstream s;
  s << R"({"description": "van de Hulst slab", "camera": {"type": "orthographic", "eye": [)" << ex << ", "
    << ey << R"(, 0], "target": [0, 0, 0], "up": [0, 0, 1], "extent": 0.5, "resolution": [8, 8]},
    "media": [{"name": "slab", "sigma_t": 1, "albedo": 0.8, "g": 0}],
    "materials": [{"name": "boundary", "type": "null"}],
    "shapes": [{"type": "box", "min": [-40, -1, -40], "max": [40, 1, 40], "material": "boundary",
                "medium": "slab"}],
    "lights": [{"type": "directional", "direction": [)"
    << sin0 << ", " << -mu0 << R"(, 0], "irradiance": )" << irradiance << "}]}";
  return s.str();
}

TEST(PublishedValues, VanDeHulstSlabRadiance) {
  const auto rows = ReadVanDeHulst();
  ASSERT_EQ(rows.size(), 2u) << "reference table not found or changed";
  const double E = kPi;  // so that the radiance reads as R mu0
  for (const VdhRow& row : rows) {
    const Rendered refl = Render(VdhSlab(row.mu0, false, E), "volpath", 2048, {}, 31);
    ExpectAgrees(ImageMean(refl.film, kColorLayer, 0), row.r * row.mu0,
                 "reflection, mu0 = " + std::to_string(row.mu0), 4.0, 0.01);
    if (row.t < 0) continue;
    const Rendered trans = Render(VdhSlab(row.mu0, true, E), "volpath", 2048, {}, 32);
    ExpectAgrees(ImageMean(trans.film, kColorLayer, 0), row.t * row.mu0,
                 "diffuse transmission, mu0 = " + std::to_string(row.mu0), 4.0, 0.01);
  }
}

}  // namespace
}  // namespace haze::test
