// Published radiative-transfer cases, one harness for every integrator
// (../shared/reference/, copied to tests/data/reference/; sources there):
//
// - flux level, by light tracing into a flux meter (scene format, camera
//   "flux_meter"): total reflectance and transmittance of plane-parallel
//   slabs under a normally incident collimated beam, matched and Fresnel
//   boundaries (slabs.tsv), the isotropic half-space's plane albedo R(mu0)
//   (semi_infinite.tsv) and its single-scattering closed form R1(mu0);
// - radiance level, for every camera-side integrator: van de Hulst's
//   R(mu, mu0) and T(mu, mu0) (radiance_vdh.tsv), Chandrasekhar's half-space
//   R(1, 1) = albedo H(1)^2 / 8 from the published H(1) (semi_infinite.tsv),
//   and the exact single-scattering radiance of a half-space for any albedo,
//   g and angles, L1 = albedo p(cos theta) E mu0 / (mu + mu0); under a
//   smooth refractive interface too, for vrl, whose manifold next-event
//   estimation is the only way from inside to a directional light.
//
// Media are built from the case's parameters, so any row of the same kind is
// a case: slabs as wide and half-spaces as deep as their diffusion length
// requires (~1e-5 of the value leaves through the sides or the bottom).
// Each case passes within 3 combined standard errors (the render's, from
// its variance over passes, and the table's last digit), Sidak-corrected for
// the number of cases: the file as a whole has the false-alarm rate of one
// 3-sigma test (each case gets 4.17 sigma of its 90). Images are 1 x 1
// pixel: light tracers and vrl splat one path into many pixels, whose errors
// would be correlated. HAZE_TEST_SCALE=10 (ctest label "long") multiplies
// every budget.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/physics/render_helpers.h"

namespace haze::test {
namespace {

int64_t Scaled(int64_t passes) {
  const char* env = std::getenv("HAZE_TEST_SCALE");
  const double scale = env ? std::atof(env) : 1.0;
  return int64_t(std::llround(double(passes) * (scale > 0 ? scale : 1.0)));
}

std::vector<std::vector<std::string>> ReadTable(const std::string& name) {
  std::ifstream in(std::string(HAZE_SOURCE_DIR) + "/tests/data/reference/" + name);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::vector<std::string> fields;
    for (std::string f; ss >> f;) fields.push_back(f);
    rows.push_back(fields);
  }
  return rows;
}

// A published value's own uncertainty: half a unit of its last digit.
double LastDigitError(const std::string& value) {
  const size_t dot = value.find('.');
  const int decimals = dot == std::string::npos ? 0 : int(value.size() - dot - 1);
  return 0.5 * std::pow(10.0, -decimals);
}

// Cases in this file: flux level 26 (11 slab R/T, 3 unscattered parts, 12
// half-space R and R1), radiance level 12 per camera method (3 van de Hulst,
// 3 half-space R(1, 1), 6 single scattering) x 5, and 4 cases of single
// scattering under a refractive interface (vrl).
constexpr int kCases = 90;

// Per-case bound for a family-wise false-alarm rate of one two-sided
// 3-sigma test over kCases independent cases (Sidak): erfc(k / sqrt 2) =
// 1 - (1 - erfc(3 / sqrt 2))^(1 / kCases), solved by bisection.
double CaseSigmas() {
  const double family = std::erfc(3.0 / std::sqrt(2.0));
  const double per_case = 1.0 - std::pow(1.0 - family, 1.0 / kCases);
  double lo = 3, hi = 10;
  for (int i = 0; i < 64; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::erfc(mid / std::sqrt(2.0)) > per_case ? lo : hi) = mid;
  }
  return lo;
}

void ExpectCase(const Estimate& e, double expected, double ref_error, const std::string& what,
                double max_rel_se = 0.02) {
  static const double k = CaseSigmas();
  const double combined = std::sqrt(e.se * e.se + ref_error * ref_error);
  std::printf("  %-64s %.5f +- %.5f, published %.5f (%+.2f sigma)\n", what.c_str(), e.mean, e.se, expected,
              (e.mean - expected) / combined);
  EXPECT_LT(e.se, max_rel_se * std::abs(expected) + 1e-6) << what << ": too noisy to be a test";
  EXPECT_NEAR(e.mean, expected, k * combined) << what << ": measured " << e.mean << " +- " << e.se
                                              << ", published " << expected << " +- " << ref_error;
}

struct Slab {
  double albedo, tau, g, ior;  // tau = infinity: a half-space
};

// Distance over which the medium's diffuse field decays by e (diffusion
// theory, at least one mean free path): sets how wide and deep "infinite" is.
double DiffusionLength(const Slab& s) {
  const double sigma_a = 1.0 - s.albedo, sigma_tr_reduced = sigma_a + s.albedo * (1.0 - s.g);
  return std::max(1.0, 1.0 / std::sqrt(3.0 * sigma_a * sigma_tr_reduced));
}

// Where the slab's light is measured, and from where it is lit.
struct Geometry {
  enum class Sensor { kMeterAbove, kMeterBelow, kCameraAbove, kCameraBelow } sensor;
  double mu0 = 1;            // cosine of the light's incidence (light in the x-y plane, from -x)
  double mu = 1;             // camera: cosine of the view from the normal (on the light's side, -x)
  bool far_pinhole = false;  // a distant pinhole and spot instead of ortho + directional (bdpt)
  bool wide_view = false;    // cameras: see a wide patch (light tracers catch more paths)
};

// bdpt's stand-ins for the collimated geometry: a spot at kFar (its beam
// spreads by at most 5e-3 rad over the slab) and a pinhole at kFarCamera
// (rays within 3e-4 rad of the view direction). Errors of the first order
// in the angles cancel over the symmetric spread.
constexpr double kFar = 1e4, kFarCamera = 1e3;

// The slab fills -depth < y < 0 (sigma_t = 1: scene units are mean free
// paths), x and z within +-half_width. Light of irradiance E on a plane
// normal to it, with E chosen so that the measured value reads as the
// published quantity: flux meters read R (or T) when E mu0 = 1, cameras read
// R(mu, mu0) = pi L / (mu0 E) when E mu0 = pi.
std::string SlabScene(const Slab& slab, const Geometry& setup) {
  const double ld = DiffusionLength(slab);
  const double depth = std::isinf(slab.tau) ? 12.0 * ld : slab.tau;
  const bool meter =
      setup.sensor == Geometry::Sensor::kMeterAbove || setup.sensor == Geometry::Sensor::kMeterBelow;
  // Sensors see a wide patch (light tracers then catch many paths), and the
  // slab reaches 12 diffusion lengths beyond what they see.
  const double view_half = meter || setup.wide_view ? 16.0 * ld : 0.25, view_mu = meter ? 1.0 : setup.mu;
  const double half_width = view_half / view_mu + 8.0 * ld + 2.0;
  const bool above =
      setup.sensor == Geometry::Sensor::kMeterAbove || setup.sensor == Geometry::Sensor::kCameraAbove;
  const double sin0 = std::sqrt(1.0 - setup.mu0 * setup.mu0);
  const Vec3 light_dir(sin0, -setup.mu0, 0);  // direction of travel
  const double e_times_mu0 = meter ? 1.0 : kPi;

  std::ostringstream s;
  s.precision(17);
  s << R"({"description": "published slab case", "camera": )";
  const double surface_y = above ? 0.0 : -depth;
  if (meter) {
    // Near the surface, facing it: catches what leaves it toward the meter.
    // Farther off than the rays' surface offset (1e-5 of the coordinates).
    const double y = above ? 0.05 : -depth - 0.05;
    s << R"({"type": "flux_meter", "eye": [0, )" << y << R"(, 0], "target": [0, )" << surface_y
      << R"(, 0], "up": [0, 0, 1], "extent": )" << 2 * view_half << R"(, "resolution": [1, 1]})";
  } else {
    // An orthographic camera's image plane must stay clear of the slab.
    const double sinv = std::sqrt(1.0 - setup.mu * setup.mu);
    const double dist = setup.far_pinhole ? kFarCamera : 2.0 * view_half + 5.0;
    const double ex = -dist * sinv, ey = surface_y + (above ? 1.0 : -1.0) * dist * setup.mu;
    const Vec3 up = setup.mu > 0.999 ? Vec3(0, 0, 1) : Vec3(0, 1, 0);
    const double fov = 2.0 * std::atan(view_half / kFarCamera) * 180.0 / kPi;
    s << R"({"type": ")" << (setup.far_pinhole ? "perspective" : "orthographic") << R"(", "eye": [)" << ex
      << ", " << ey << R"(, 0], "target": [0, )" << surface_y << R"(, 0], "up": [)" << up.x << ", " << up.y
      << ", " << up.z << "], ";
    if (setup.far_pinhole) {
      s << R"("fov": )" << fov;
    } else {
      s << R"("extent": )" << 2 * view_half;
    }
    s << R"(, "resolution": [1, 1]})";
  }
  s << R"(, "media": [{"name": "slab", "sigma_t": 1, "albedo": )" << slab.albedo << R"(, "g": )" << slab.g
    << "}]";
  if (slab.ior == 1.0) {
    s << R"(, "materials": [{"name": "boundary", "type": "null"}])";
  } else {
    s << R"(, "materials": [{"name": "boundary", "type": "dielectric", "ior": )" << slab.ior << "}]";
  }
  s << R"(, "shapes": [{"type": "box", "min": [)" << -half_width << ", " << -depth << ", " << -half_width
    << R"(], "max": [)" << half_width << R"(, 0, )" << half_width
    << R"(], "material": "boundary", "medium": "slab"}])";
  if (setup.far_pinhole) {
    const Vec3 p = -light_dir * kFar;
    const double cone = std::atan(half_width / kFar) * 180.0 / kPi;
    s << R"(, "lights": [{"type": "spot", "position": [)" << p.x << ", " << p.y << ", " << p.z
      << R"(], "target": [0, 0, 0], "intensity": )" << e_times_mu0 / setup.mu0 * kFar * kFar
      << R"(, "cone_degrees": )" << cone << "}]}";
  } else {
    s << R"(, "lights": [{"type": "directional", "direction": [)" << light_dir.x << ", " << light_dir.y
      << R"(, 0], "irradiance": )" << e_times_mu0 / setup.mu0 << "}]}";
  }
  return s.str();
}

// ---------------------------------------------------------------------------
// Flux level: lighttrace into flux meters.

constexpr int kMeterPaths = 4096;  // light paths per pass

Estimate MeterReading(const Slab& slab, Geometry::Sensor sensor, double mu0, int64_t passes, uint64_t seed,
                      int layer = kColorLayer) {
  const Rendered r = Render(SlabScene(slab, {sensor, mu0}), "lighttrace", Scaled(passes),
                            {{"paths", std::to_string(kMeterPaths)}}, seed);
  return ImageMean(r.film, layer, 0);
}

TEST(PublishedCases, SlabTotalReflectanceAndTransmittance) {
  const auto rows = ReadTable("slabs.tsv");
  ASSERT_EQ(rows.size(), 6u) << "tests/data/reference/slabs.tsv not found or changed";
  uint64_t seed = 100;
  for (const auto& row : rows) {
    const Slab slab{std::stod(row[0]), row[1] == "inf" ? kInf : std::stod(row[1]), std::stod(row[2]),
                    std::stod(row[3])};
    const std::string what = "slab albedo " + row[0] + ", tau " + row[1] + ", g " + row[2] + ", n " + row[3];
    // Passes for ~0.3-0.5 % relative error; long diffusive paths cost more each.
    const int64_t passes = slab.albedo > 0.95 ? 160 : 240;
    ExpectCase(MeterReading(slab, Geometry::Sensor::kMeterAbove, 1.0, passes, ++seed), std::stod(row[4]),
               LastDigitError(row[4]), what + ": R");
    if (row[5] != "-")
      ExpectCase(MeterReading(slab, Geometry::Sensor::kMeterBelow, 1.0, passes, ++seed), std::stod(row[5]),
                 LastDigitError(row[5]), what + ": T");
  }
}

TEST(PublishedCases, SlabUnscatteredPartsMatchTheirClosedForm) {
  // README of the reference values: r = ((n-1)/(n+1))^2, optical thickness b.
  for (const double n : {1.0, 1.4}) {
    const Slab slab{0.9, 1.5, 0.5, n};
    const double r = (n - 1) * (n - 1) / ((n + 1) * (n + 1)), e2b = std::exp(-2.0 * slab.tau);
    const double r0 = r + (1 - r) * (1 - r) * r * e2b / (1 - r * r * e2b);
    const double t0 = (1 - r) * (1 - r) * std::exp(-slab.tau) / (1 - r * r * e2b);
    const std::string what = "unscattered, n = " + std::to_string(n);
    if (n > 1)
      ExpectCase(MeterReading(slab, Geometry::Sensor::kMeterAbove, 1.0, 800, 201, 1), r0, 0, what + ": R");
    ExpectCase(MeterReading(slab, Geometry::Sensor::kMeterBelow, 1.0, 160, 202, 1), t0, 0, what + ": T");
  }
}

TEST(PublishedCases, HalfSpacePlaneAlbedo) {
  const auto rows = ReadTable("semi_infinite.tsv");
  ASSERT_EQ(rows.size(), 3u) << "tests/data/reference/semi_infinite.tsv not found or changed";
  uint64_t seed = 300;
  for (const auto& row : rows) {
    const Slab slab{std::stod(row[0]), kInf, 0.0, 1.0};
    const double mu0s[2] = {1.0, 0.5};
    for (int k = 0; k < 2; ++k) {
      const std::string what = "half-space albedo " + row[0] + ", mu0 = " + std::to_string(mu0s[k]);
      const Rendered r = Render(SlabScene(slab, {Geometry::Sensor::kMeterAbove, mu0s[k]}), "lighttrace",
                                Scaled(160), {{"paths", std::to_string(kMeterPaths)}}, ++seed);
      ExpectCase(ImageMean(r.film, kColorLayer, 0), std::stod(row[size_t(2 + k)]),
                 LastDigitError(row[size_t(2 + k)]), what + ": R");
      // Single scattering alone is exact (README): R1 = (albedo/2) [1 - mu0 ln(1 + 1/mu0)].
      const double r1 = 0.5 * slab.albedo * (1.0 - mu0s[k] * std::log(1.0 + 1.0 / mu0s[k]));
      ExpectCase(ImageMean(r.film, r.film.layout().OrderLayer(1), 0), r1, 0, what + ": R1 (order 1)");
    }
  }
}

TEST(PublishedCases, OnlyLightTracersMeasureFluxMeters) {
  const auto scene = SceneFromJson(SlabScene({0.5, 1.0, 0.0, 1.0}, {Geometry::Sensor::kMeterAbove, 1.0}));
  RenderSettings settings;
  settings.layout = FilmLayout(1, 1, 3);
  for (const IntegratorEntry& entry : IntegratorTable()) {
    if (entry.measures_flux) continue;
    try {
      entry.factory(*scene, settings, ResolveParams(entry, {}));
      ADD_FAILURE() << entry.name << " accepted a flux meter";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("cannot measure a flux_meter camera"), std::string::npos)
          << e.what();
    }
  }
}

// ---------------------------------------------------------------------------
// Radiance level: every camera-side integrator.

struct CameraMethod {
  std::string name;  // test label
  std::string integrator;
  std::map<std::string, std::string> params;
  int64_t passes;                 // per unit of work below
  bool far_pinhole;               // no orthographic camera or directional light (bdpt)
  bool wide_view;                 // a light tracer: the camera sees a wide patch
  double high_albedo_work = 0.5;  // budget factor on the albedo-0.99 half-space
  // Relative standard error a case must reach to count as a test. vrl's is
  // 4 %: its estimates are heavy-tailed in these unbounded media, where most
  // VRLs lie far from the one camera ray; the test still catches a 17 %
  // error, and the long label (10x) reaches 1.3 %.
  double max_rel_se = 0.02;
};

void PrintTo(const CameraMethod& m, std::ostream* os) { *os << m.name; }

class RadianceCases : public ::testing::TestWithParam<CameraMethod> {
 protected:
  Estimate Measure(const Slab& slab, Geometry setup, double work, uint64_t seed, int layer = kColorLayer) {
    const CameraMethod& m = GetParam();
    setup.far_pinhole = m.far_pinhole;
    setup.wide_view = m.wide_view;
    const Rendered r = Render(SlabScene(slab, setup), m.integrator, Scaled(int64_t(double(m.passes) * work)),
                              m.params, seed);
    return ImageMean(r.film, layer, 0);
  }
  void Expect(const Estimate& e, double expected, double ref_error, const std::string& what) {
    ExpectCase(e, expected, ref_error, GetParam().name + ", " + what, GetParam().max_rel_se);
  }
};

TEST_P(RadianceCases, VanDeHulstSlab) {
  const auto rows = ReadTable("radiance_vdh.tsv");
  ASSERT_EQ(rows.size(), 2u) << "tests/data/reference/radiance_vdh.tsv not found or changed";
  const Slab slab{0.8, 2.0, 0.0, 1.0};
  uint64_t seed = 400;
  for (const auto& row : rows) {
    const double mu0 = std::stod(row[0]);
    const std::string what = "van de Hulst mu = 0.5, mu0 = " + row[0];
    Expect(Measure(slab, {Geometry::Sensor::kCameraAbove, mu0, 0.5}, 1.0, ++seed), std::stod(row[1]),
           LastDigitError(row[1]), what + ": R");
    if (row[2] != "-")
      Expect(Measure(slab, {Geometry::Sensor::kCameraBelow, mu0, 0.5}, 1.0, ++seed), std::stod(row[2]),
             LastDigitError(row[2]), what + ": T (diffuse)");
  }
}

TEST_P(RadianceCases, HalfSpaceAtNormalIncidenceAndView) {
  // Chandrasekhar: R(mu, mu0) = (albedo / 4) H(mu) H(mu0) / (mu + mu0).
  const auto rows = ReadTable("semi_infinite.tsv");
  ASSERT_EQ(rows.size(), 3u);
  uint64_t seed = 500;
  for (const auto& row : rows) {
    const double albedo = std::stod(row[0]), h1 = std::stod(row[1]);
    const double expected = albedo * h1 * h1 / 8.0;
    const double ref_error = albedo * h1 / 4.0 * LastDigitError(row[1]);
    // Highly scattering half-spaces have long paths: costlier samples, and
    // more of them for gatherers whose variance grows with the path length.
    const double work = albedo > 0.95 ? GetParam().high_albedo_work : 1.0;
    Expect(Measure({albedo, kInf, 0.0, 1.0}, {Geometry::Sensor::kCameraAbove, 1.0, 1.0}, work, ++seed),
           expected, ref_error, "half-space albedo " + row[0] + ": R(1, 1)");
  }
}

TEST_P(RadianceCases, HalfSpaceSingleScatteringAnyPhase) {
  // L1 = albedo p(cos theta) E mu0 / (mu + mu0), cos theta between the light's
  // and the view's directions of travel; read as pi L1 / (mu0 E).
  uint64_t seed = 600;
  for (const double g : {0.0, 0.6, -0.4}) {
    for (const auto& [mu0, mu] : {std::pair{1.0, 0.5}, std::pair{0.6, 0.8}}) {
      const double albedo = 0.7;
      const Vec3 light(std::sqrt(1 - mu0 * mu0), -mu0, 0), view(-std::sqrt(1 - mu * mu), mu, 0);
      const double expected = kPi * albedo * HenyeyGreenstein(Dot(light, view), g) / (mu + mu0);
      const Estimate e =
          Measure({albedo, kInf, g, 1.0}, {Geometry::Sensor::kCameraAbove, mu0, mu}, 0.5, ++seed, 2);
      Expect(e, expected, 0,
             "half-space order 1, g = " + std::to_string(g) + ", mu0 = " + std::to_string(mu0) +
                 ", mu = " + std::to_string(mu));
    }
  }
}

TEST(PublishedCases, VrlHalfSpaceSingleScatteringUnderARefractiveInterface) {
  // The same half-space under a smooth interface of index n: the beam
  // refracts in (Fresnel T0, cosine mu0', perpendicular irradiance
  // E T0 mu0 / mu0'), scatters once and refracts out (T1, mu', radiance
  // / n^2), so pi L1 / (mu0 E) = pi albedo p(cos theta') T0 T1 / (n^2 (mu0' + mu')),
  // theta' between the refracted directions. No sampled direction hits the
  // directional light from inside: only manifold NEE renders this.
  uint64_t seed = 700;
  for (const double n : {1.33, 1.6}) {
    for (const auto& [mu0, mu] : {std::pair{1.0, 0.5}, std::pair{0.6, 0.8}}) {
      const double albedo = 0.7, g = 0.4;
      const double sin0 = std::sqrt(1 - mu0 * mu0), sinv = std::sqrt(1 - mu * mu);
      const double mu0_in = std::sqrt(1 - sin0 * sin0 / (n * n)),
                   mu_in = std::sqrt(1 - sinv * sinv / (n * n));
      const Vec3 light(sin0 / n, -mu0_in, 0), view(-sinv / n, mu_in, 0);  // directions of travel inside
      const double t0 = 1 - FresnelDielectric(mu0, n), t1 = 1 - FresnelDielectric(mu, n);
      const double expected =
          kPi * albedo * HenyeyGreenstein(Dot(light, view), g) * t0 * t1 / (n * n * (mu0_in + mu_in));
      const Rendered r = Render(SlabScene({albedo, kInf, g, n}, {Geometry::Sensor::kCameraAbove, mu0, mu}),
                                "vrl", Scaled(16000), {{"vrl_paths", "16"}}, ++seed);
      ExpectCase(ImageMean(r.film, 2, 0), expected, 0,
                 "vrl half-space order 1, n = " + std::to_string(n) + ", mu0 = " + std::to_string(mu0) +
                     ", mu = " + std::to_string(mu));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    PublishedCases, RadianceCases,
    ::testing::Values(CameraMethod{"volpath", "volpath", {}, 40000, false, false},
                      CameraMethod{"volpath_far", "volpath", {}, 40000, true, false},
                      CameraMethod{"lighttrace", "lighttrace", {{"paths", "64"}}, 1000, false, true},
                      CameraMethod{"bdpt", "bdpt", {{"max_depth", "1000"}}, 20000, true, false, 1.0},
                      CameraMethod{"vrl", "vrl", {{"vrl_paths", "64"}}, 10000, false, false, 4.0, 0.04}),
    [](const ::testing::TestParamInfo<CameraMethod>& param) { return param.param.name; });

}  // namespace
}  // namespace haze::test
