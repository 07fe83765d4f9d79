// A loaded, validated scene: camera, materials, media, shapes, lights and
// the ray accelerator. Immutable once loaded; shared by all render threads.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/scene/accel.h"
#include "engine/scene/camera.h"
#include "engine/scene/lights.h"
#include "engine/scene/materials.h"
#include "engine/scene/media.h"
#include "engine/scene/shapes.h"

namespace haze {

struct Scene {
  std::string file;         // path it was loaded from (for messages)
  std::string description;  // what the scene is for
  uint64_t hash = 0;        // xxh64 of the canonical JSON and every mesh file's bytes

  Camera camera;
  std::vector<Material> materials;
  std::vector<Medium> media;
  std::vector<Shape> shapes;
  std::vector<Light> lights;     // delta lights from "lights", then one area light per emissive shape
  std::vector<int> shape_light;  // shape index -> light index, or -1
  int camera_medium = -1;        // medium filling space outside every shape (-1: vacuum)
  Bounds3 bounds;                // of all shapes

  std::unique_ptr<Accel> accel;

  bool Intersect(const Ray& ray, SurfaceHit* hit, unsigned set = kAllShapes) const {
    return accel->Intersect(ray, hit, set);
  }
  bool Occluded(const Ray& ray, unsigned set = kAllShapes) const { return accel->Occluded(ray, set); }
  const Material& MaterialAt(const SurfaceHit& hit) const {
    return materials[size_t(shapes[size_t(hit.shape)].material)];
  }
  /// Radius of a sphere around the scene bounds (for directional lights).
  double BoundingRadius() const;
};

/// Reads, validates and builds a scene. Throws InputError naming the file,
/// the JSON pointer and what was expected; no rendering work happens before.
std::unique_ptr<Scene> LoadScene(const std::string& path);

/// Same from parsed JSON; relative mesh paths resolve against base_dir.
std::unique_ptr<Scene> ParseScene(const nlohmann::json& json, const std::string& file_for_messages,
                                  const std::string& base_dir);

}  // namespace haze
