// Scenes shared by several physics tests.
#pragma once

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

}  // namespace haze::test
