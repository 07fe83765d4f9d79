// The "shapes" part of the scene loader: spheres, rectangles, boxes and mesh
// files, their transforms, and the rules tying shapes to materials and media.
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/scene/scene_loader.h"

namespace haze::scene_loader {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Affine map p -> m p + t.
struct Affine {
  double m[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  Vec3 t;

  Vec3 Apply(const Vec3& p) const {
    Vec3 out = t;
    for (int r = 0; r < 3; ++r) out[r] += m[r][0] * p.x + m[r][1] * p.y + m[r][2] * p.z;
    return out;
  }
  double Determinant() const {
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  }
  // this = a * this (a applied after the current map; linear part only).
  void PreMultiply(const double a[3][3]) {
    double out[3][3];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out[r][c] = a[r][0] * m[0][c] + a[r][1] * m[1][c] + a[r][2] * m[2][c];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m[r][c] = out[r][c];
  }
};

// One {"axis", "degrees"} rotation, right-handed (Rodrigues' formula).
void ParseRotation(ParamView p, Affine* xf) {
  CheckKeys(p, {"axis", "degrees"});
  const Vec3 axis = p.Vector("axis");
  if (Length(axis) == 0) p.Fail("axis", "the rotation axis must be non-zero");
  const Vec3 a = Normalize(axis);
  const double theta = p.Number("degrees") * kPi / 180.0;
  const double c = std::cos(theta), s = std::sin(theta), k = 1.0 - c;
  const double r[3][3] = {{c + k * a.x * a.x, k * a.x * a.y - s * a.z, k * a.x * a.z + s * a.y},
                          {k * a.y * a.x + s * a.z, c + k * a.y * a.y, k * a.y * a.z - s * a.x},
                          {k * a.z * a.x - s * a.y, k * a.z * a.y + s * a.x, c + k * a.z * a.z}};
  xf->PreMultiply(r);
}

// {"scale", "rotate", "translate"}: scale first, then the rotations in order, then the translation.
Affine ParseTransform(const json& raw, ParamView p) {
  CheckKeys(p, {"scale", "rotate", "translate"});
  Affine xf;
  if (p.Has("scale")) {
    const Vec3 s = raw.at("scale").is_number() ? Vec3(1, 1, 1) * p.Number("scale") : p.Vector("scale");
    if (s.x == 0 || s.y == 0 || s.z == 0) p.Fail("scale", "scale factors must be non-zero");
    for (int i = 0; i < 3; ++i) xf.m[i][i] = s[i];
  }
  if (p.Has("rotate")) {
    const json& rot = raw.at("rotate");
    if (rot.is_object()) {
      ParseRotation(p.Object("rotate"), &xf);
    } else if (rot.is_array()) {
      for (const ParamView& r : p.ObjectArray("rotate")) ParseRotation(r, &xf);
    } else {
      p.Fail("rotate", "expected an object {\"axis\": [x, y, z], \"degrees\": d} or an array of them, got " +
                           JsonTypeName(rot));
    }
  }
  xf.t = p.Vector("translate", Vec3());
  return xf;
}

// Applies a transform to a mesh. A mirroring map (negative determinant)
// reverses the apparent winding, so the triangles are flipped to keep the
// normals where the transformed surface's normals really point.
void TransformMesh(const Affine& xf, Shape* mesh) {
  for (Vec3& v : mesh->positions) v = xf.Apply(v);
  if (xf.Determinant() < 0) FlipOrientation(*mesh);
}

Shape ParseMesh(const json& raw, ParamView& p, const std::string& base_dir,
                std::vector<std::string>* mesh_files) {
  const std::string file = p.String("file");
  fs::path path(file);
  if (path.is_relative()) path = fs::path(base_dir) / path;
  const std::string resolved = path.lexically_normal().string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) p.Fail("file", "mesh file not found: " + resolved);
  Shape s;
  s.type = ShapeType::kMesh;
  try {
    LoadMeshFile(resolved, s.positions, s.triangles);
  } catch (const std::exception& e) {
    p.Fail("file", std::string("cannot load mesh: ") + e.what());
  }
  if (p.Has("transform")) TransformMesh(ParseTransform(raw.at("transform"), p.Object("transform")), &s);
  s.closed = IsClosedMesh(s.triangles);
  mesh_files->push_back(resolved);
  return s;
}

}  // namespace

Shape ParseShape(const json& raw, ParamView p, int index, const Scene& scene, const std::string& base_dir,
                 std::vector<std::string>* mesh_files) {
  const std::string type = p.Choice("type", {"sphere", "rectangle", "box", "mesh"});
  if (type == "sphere") {
    CheckKeys(p, {"type", "name", "material", "medium", "emission", "emission_side", "center", "radius"});
  } else if (type == "rectangle") {
    CheckKeys(p, {"type", "name", "material", "medium", "emission", "emission_side", "center", "u", "v"});
  } else if (type == "box") {
    CheckKeys(p,
              {"type", "name", "material", "medium", "emission", "emission_side", "min", "max", "transform"});
  } else {
    CheckKeys(p, {"type", "name", "material", "medium", "emission", "emission_side", "file", "transform"});
  }

  Shape s;
  if (type == "sphere") {
    s.type = ShapeType::kSphere;
    s.center = p.Vector("center");
    s.radius = p.Positive("radius");
    s.closed = true;
  } else if (type == "rectangle") {
    const Vec3 center = p.Vector("center");
    const Vec3 u = p.Vector("u");
    const Vec3 v = p.Vector("v");
    // Relative test: parallel edges, or a zero edge, leave no area.
    if (!(Length(Cross(u, v)) > 1e-12 * Length(u) * Length(v)) || Length(u) == 0 || Length(v) == 0)
      p.Fail("v", "u and v must be non-zero and not parallel: the rectangle would have no area");
    s = MakeRectangle(center, u, v);
    s.closed = false;
  } else if (type == "box") {
    const Vec3 lo = p.Vector("min");
    const Vec3 hi = p.Vector("max");
    for (int k = 0; k < 3; ++k) {
      if (!(hi[k] > lo[k]))
        p.Fail("max", std::string("max must exceed min on every axis; on ") + "xyz"[k] + ": " +
                          std::to_string(hi[k]) + " <= " + std::to_string(lo[k]));
    }
    s = MakeBox(lo, hi);
    if (p.Has("transform")) TransformMesh(ParseTransform(raw.at("transform"), p.Object("transform")), &s);
    s.closed = true;
  } else {
    s = ParseMesh(raw, p, base_dir, mesh_files);
  }
  // Closed meshes face outward whatever the file's winding: media and
  // dielectrics rely on the normal telling inside from outside.
  if (s.type == ShapeType::kMesh && s.closed && SignedVolume(s) < 0) FlipOrientation(s);

  s.name = p.String("name", "shapes/" + std::to_string(index));

  std::vector<std::string> names;
  for (const Material& m : scene.materials) names.push_back(m.name);
  s.material = LookUpName(p, "material", names, "material");
  const Material& material = scene.materials[size_t(s.material)];

  if (p.Has("medium")) {
    names.clear();
    for (const Medium& m : scene.media) names.push_back(m.name);
    s.interior_medium = LookUpName(p, "medium", names, "medium");
    if (!s.closed) p.Fail("medium", "a medium needs a closed surface; this " + type + " is open");
    if (material.type == MaterialType::kDiffuse || material.type == MaterialType::kMirror)
      p.Fail("medium", "an opaque surface hides its interior medium; use a dielectric or null material");
  } else if (material.type == MaterialType::kNull) {
    p.Fail("material",
           "a null boundary without a medium has no effect; give the shape a \"medium\" or another material");
  }

  if (p.Has("emission")) {
    s.emission = p.Color("emission");
    s.emit_front = p.Choice("emission_side", {"front", "back"}, "front") == "front";
  } else if (p.Has("emission_side")) {
    p.Fail("emission_side", "emission_side is only meaningful together with \"emission\"");
  }
  return s;
}

}  // namespace haze::scene_loader
