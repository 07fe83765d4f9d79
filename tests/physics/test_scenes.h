// Scenes shared by several physics tests.
#pragma once

#include <string>

namespace haze::test {

// A small scattering cube (index-matched, chromatic, g = 0.3) on a diffuse
// floor under an area light: every scattering order contributes.
inline constexpr const char* kAreaLitCube = R"({
  "description": "scattering cube under an area light",
  "camera": {"eye": [0, 1.2, 3], "target": [0, 0.3, 0], "fov": 35, "resolution": [16, 16]},
  "media": [{"name": "milk", "sigma_a": [0.02, 0.05, 0.1], "sigma_s": [1.5, 2.0, 2.5], "g": 0.3}],
  "materials": [{"name": "boundary", "type": "null"}, {"name": "floor", "type": "diffuse", "reflectance": 0.6},
                {"name": "lamp", "type": "diffuse", "reflectance": 0}],
  "shapes": [
    {"type": "box", "min": [-0.5, 0, -0.5], "max": [0.5, 1, 0.5], "material": "boundary", "medium": "milk"},
    {"type": "rectangle", "center": [0, 0, 0], "u": [0, 0, 6], "v": [6, 0, 0], "material": "floor"},
    {"type": "rectangle", "center": [0, 2.5, 0], "u": [1, 0, 0], "v": [0, 0, 1], "material": "lamp",
     "emission": 8}
  ]
})";

// A scattering sphere behind a smooth IOR-1.5 boundary on a diffuse floor,
// under an area light: volpath can render it (by sampling through the
// glass), so it checks bdpt's radiance/importance handling at refraction.
inline std::string GlassScene(const std::string& light_json, const std::string& extra_shapes = "") {
  return R"({
    "description": "milk behind glass",
    "camera": {"eye": [0, 1.0, 3], "target": [0, 0.45, 0], "fov": 35, "resolution": [16, 16]},
    "media": [{"name": "milk", "sigma_a": [0.02, 0.04, 0.08], "sigma_s": [3, 3.5, 4], "g": 0.5}],
    "materials": [{"name": "glass", "type": "dielectric", "ior": 1.5},
                  {"name": "floor", "type": "diffuse", "reflectance": 0.5},
                  {"name": "lamp", "type": "diffuse", "reflectance": 0}],
    "shapes": [{"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "glass", "medium": "milk"},
               {"type": "rectangle", "center": [0, 0, 0], "u": [0, 0, 6], "v": [6, 0, 0], "material": "floor"})" +
         extra_shapes + R"(],
    "lights": [)" +
         light_json + R"(]
  })";
}

inline constexpr const char* kLamp = R"(,
  {"type": "rectangle", "center": [0, 2.5, 0], "u": [2, 0, 0], "v": [0, 0, 2], "material": "lamp", "emission": 4})";

// Where the fog of DeltaLights() is.
enum class Fog {
  kNone,
  kAroundObjects,  // a fog sphere around the objects, the camera outside it
  kCameraInside,   // fog filling space, the camera in it
};

// A point light inside an index-matched absorbing sphere (its photons start
// inside a medium) next to a scattering sphere; without fog, a spot and a
// directional light as well. The ink keeps scattering away from the point
// light. Two singular cases are kept out of the tests on purpose:
// - a delta light inside a *scattering* medium gives next-event estimation
//   infinite variance (1/d^2 at nearby vertices);
// - the camera inside a scattering medium does the same to light tracing's
//   camera connection (importance ~ 1/d^2 at vertices near the pinhole).
// No standard-error test can judge an estimator of infinite variance, so
// lighttrace is compared only with Fog::kAroundObjects.
inline std::string DeltaLights(Fog fog) {
  const bool bounded = fog == Fog::kAroundObjects, inside = fog == Fog::kCameraInside;
  return std::string(R"({
  "description": "delta lights, one inside a medium",
  "camera": {"eye": [0, 1.5, 4], "target": [0, 0.5, 0], "fov": 40, "resolution": [16, 16]},)") +
         (inside ? R"("camera_medium": "fog",)" : "") + R"(
  "media": [{"name": "juice", "sigma_a": [0.1, 0.3, 0.6], "sigma_s": 2.0, "g": -0.2},
            {"name": "ink", "sigma_a": [0.5, 1.0, 2.0], "sigma_s": 0},
            {"name": "fog", "sigma_a": 0.02, "sigma_s": 0.1, "g": 0.5}],
  "materials": [{"name": "boundary", "type": "null"}, {"name": "floor", "type": "diffuse", "reflectance": 0.5}],
  "shapes": [
    {"type": "sphere", "center": [-0.4, 0.5, 0], "radius": 0.5, "material": "boundary", "medium": "juice"},
    {"type": "sphere", "center": [0.8, 0.4, 0.3], "radius": 0.4, "material": "boundary", "medium": "ink"},)" +
         (bounded ? R"(
    {"type": "sphere", "center": [0, 0.5, 0], "radius": 2.5, "material": "boundary", "medium": "fog"},)"
                  : "") +
         R"(
    {"type": "rectangle", "center": [0, 0, 0], "u": [0, 0, 8], "v": [8, 0, 0], "material": "floor"}
  ],
  "lights": [
    {"type": "point", "position": [0.85, 0.45, 0.3], "intensity": 3})" +
         (fog == Fog::kNone ? R"(,
    {"type": "spot", "position": [-1.5, 2.5, 1], "target": [-0.4, 0, 0], "intensity": 6, "cone_degrees": 30,
     "falloff_degrees": 20},
    {"type": "directional", "direction": [-1, -2, -0.5], "irradiance": 0.5})"
                            : "") +
         R"(
  ]
})";
}

}  // namespace haze::test
