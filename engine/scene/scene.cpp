// The scene loader (format: docs/scene-format.md). Every object goes through
// a ParamView so that each bad value names its file and JSON pointer, and
// every unknown key is an error; the shapes part is in scene_loader_shapes.cpp.
#include "engine/scene/scene.h"

#include <xxhash.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "engine/scene/scene_loader.h"
#include "engine/util/json_params.h"

namespace haze {

namespace scene_loader {

void CheckKeys(ParamView& p, std::initializer_list<const char*> keys) {
  for (const char* k : keys) p.Has(k);
  p.CheckUnused();
}

int LookUpName(ParamView& p, const std::string& key, const std::vector<std::string>& names,
               const std::string& kind) {
  const std::string name = p.String(key);
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return int(i);
  std::string known;
  for (size_t i = 0; i < names.size(); ++i) known += (i ? ", \"" : "\"") + names[i] + "\"";
  p.Fail(key, "unknown " + kind + " \"" + name + "\"; " +
                  (names.empty() ? "no " + kind + " is defined" : "known: " + known));
}

}  // namespace scene_loader

namespace {

using nlohmann::json;
using scene_loader::CheckKeys;

// Throws when `name` was already used by an earlier entry of the same array.
void CheckUniqueName(ParamView& p, const std::string& name, const std::vector<std::string>& earlier,
                     const std::string& kind) {
  for (size_t i = 0; i < earlier.size(); ++i) {
    if (earlier[i] == name) {
      const std::string first = p.pointer().substr(0, p.pointer().rfind('/')) + "/" + std::to_string(i);
      p.Fail("name", "duplicate " + kind + " name \"" + name + "\" (first defined at " + first + ")");
    }
  }
}

void ParseResolution(const json& raw, ParamView& p, Camera* c) {
  if (!p.Has("resolution")) p.Fail("resolution", "required key is missing");
  const json& r = raw.at("resolution");
  if (!r.is_array() || r.size() != 2)
    p.Fail("resolution",
           "expected an array [width, height], got " + (r.is_array() ? r.dump() : JsonTypeName(r)));
  int wh[2];
  for (size_t k = 0; k < 2; ++k) {
    const std::string ptr = p.PointerOf("resolution") + "/" + std::to_string(k);
    if (!r[k].is_number_integer()) throw InputError(p.file(), ptr, "expected an integer, got " + r[k].dump());
    // Non-negative literals parse as unsigned, negative ones as signed.
    const bool in_range = r[k].is_number_unsigned()
                              ? r[k].get<uint64_t>() >= 1 && r[k].get<uint64_t>() <= 16384
                              : r[k].get<int64_t>() >= 1 && r[k].get<int64_t>() <= 16384;
    if (!in_range) throw InputError(p.file(), ptr, "expected an integer in [1, 16384], got " + r[k].dump());
    wh[k] = r[k].get<int>();
  }
  c->width = wh[0];
  c->height = wh[1];
}

Camera ParseCamera(const json& raw, ParamView p) {
  Camera c;
  const std::string type = p.Choice("type", {"perspective", "orthographic", "flux_meter"}, "perspective");
  const bool perspective = type == "perspective";
  // The wrong projection's key gets a message that names the right one.
  if (perspective) {
    if (p.Has("extent")) p.Fail("extent", "a perspective camera has no extent; give \"fov\" (degrees)");
    CheckKeys(p, {"type", "eye", "target", "up", "fov", "fov_axis", "resolution"});
  } else {
    const std::string what = type == "orthographic" ? "an orthographic camera" : "a flux meter";
    if (p.Has("fov")) p.Fail("fov", what + " has no fov; give \"extent\" (width, scene units)");
    if (p.Has("fov_axis")) p.Fail("fov_axis", what + " has no fov_axis; \"extent\" is horizontal");
    CheckKeys(p, {"type", "eye", "target", "up", "extent", "resolution"});
  }
  c.type = perspective ? Camera::Type::kPerspective
                       : (type == "orthographic" ? Camera::Type::kOrthographic : Camera::Type::kFluxMeter);
  c.eye = p.Vector("eye");
  c.target = p.Vector("target");
  c.up = p.Vector("up", Vec3(0, 1, 0));
  if (c.eye == c.target) p.Fail("target", "target equals eye: the view direction is undefined");
  const Vec3 view = Normalize(c.target - c.eye);
  if (!(Length(Cross(view, c.up)) > 1e-9 * Length(c.up)))
    p.Fail("up", "up must be non-zero and not parallel to the view direction (target - eye)");
  if (perspective) {
    c.fov_degrees = p.Number("fov");
    if (!(c.fov_degrees > 0 && c.fov_degrees < 180))
      p.Fail("fov", "fov must be in (0, 180) degrees, got " + std::to_string(c.fov_degrees));
    c.fov_horizontal = p.Choice("fov_axis", {"vertical", "horizontal"}, "vertical") == "horizontal";
  } else {
    c.ortho_width = p.Positive("extent");
  }
  ParseResolution(raw, p, &c);
  c.Finalize();
  return c;
}

Medium ParseMedium(ParamView p) {
  CheckKeys(p, {"name", "sigma_a", "sigma_s", "sigma_t", "albedo", "g", "scale"});
  Medium m;
  m.name = p.String("name");
  const bool has_a = p.Has("sigma_a"), has_s = p.Has("sigma_s");
  const bool has_t = p.Has("sigma_t"), has_albedo = p.Has("albedo");
  const bool absorb_form = has_a || has_s, albedo_form = has_t || has_albedo;
  if (absorb_form && albedo_form) {
    p.Fail(has_t ? "sigma_t" : "albedo",
           "mixes the two forms of coefficients: give either \"sigma_a\" and \"sigma_s\", or \"sigma_t\" and "
           "\"albedo\"");
  }
  if (!absorb_form && !albedo_form)
    p.Fail("", "a medium needs either \"sigma_a\" and \"sigma_s\", or \"sigma_t\" and \"albedo\"");
  if (absorb_form) {
    if (!has_a) p.Fail("sigma_a", "required key is missing (\"sigma_a\" and \"sigma_s\" go together)");
    if (!has_s) p.Fail("sigma_s", "required key is missing (\"sigma_a\" and \"sigma_s\" go together)");
    m.sigma_a = p.Color("sigma_a");
    m.sigma_s = p.Color("sigma_s");
  } else {
    if (!has_t) p.Fail("sigma_t", "required key is missing (\"sigma_t\" and \"albedo\" go together)");
    if (!has_albedo) p.Fail("albedo", "required key is missing (\"sigma_t\" and \"albedo\" go together)");
    const RGB sigma_t = p.Color("sigma_t");
    const RGB albedo = p.Color("albedo");
    for (int i = 0; i < 3; ++i)
      if (albedo[i] > 1)
        p.Fail("albedo", "albedo components must be in [0, 1], got " + std::to_string(albedo[i]));
    m.sigma_s = sigma_t * albedo;
    m.sigma_a = sigma_t * (RGB(1) - albedo);
  }
  m.g = p.Number("g", 0.0);
  if (!(std::abs(m.g) < 1)) p.Fail("g", "|g| must be < 1, got " + std::to_string(m.g));
  const double scale = p.Positive("scale", 1.0);
  m.sigma_a *= scale;
  m.sigma_s *= scale;
  m.sigma_t = m.sigma_a + m.sigma_s;
  return m;
}

Material ParseMaterial(ParamView p) {
  Material m;
  const std::string type = p.Choice("type", {"diffuse", "dielectric", "mirror", "null"});
  if (type == "diffuse" || type == "mirror") {
    CheckKeys(p, {"name", "type", "reflectance"});
    m.type = type == "diffuse" ? MaterialType::kDiffuse : MaterialType::kMirror;
    m.reflectance = p.Color("reflectance", RGB(type == "diffuse" ? 0.5 : 1.0));
    for (int i = 0; i < 3; ++i) {
      if (m.reflectance[i] > 1)
        p.Fail("reflectance", "reflectance components must be <= 1, got " + std::to_string(m.reflectance[i]));
    }
  } else if (type == "dielectric") {
    CheckKeys(p, {"name", "type", "ior"});
    m.type = MaterialType::kDielectric;
    m.ior = p.Positive("ior", 1.5);
  } else {
    CheckKeys(p, {"name", "type"});
    m.type = MaterialType::kNull;
  }
  m.name = p.String("name");
  return m;
}

Light ParseLight(ParamView p) {
  Light l;
  const std::string type = p.Choice("type", {"point", "spot", "directional"});
  if (type == "point") {
    CheckKeys(p, {"type", "position", "intensity"});
    l.type = LightType::kPoint;
    l.position = p.Vector("position");
    l.intensity = p.Color("intensity");
  } else if (type == "spot") {
    CheckKeys(p, {"type", "position", "target", "intensity", "cone_degrees", "falloff_degrees"});
    l.type = LightType::kSpot;
    l.position = p.Vector("position");
    const Vec3 target = p.Vector("target");
    if (target == l.position) p.Fail("target", "target equals position: the spot axis is undefined");
    l.direction = Normalize(target - l.position);
    l.intensity = p.Color("intensity");
    const double cone = p.Number("cone_degrees");
    if (!(cone > 0 && cone <= 90))
      p.Fail("cone_degrees", "cone_degrees must be in (0, 90], got " + std::to_string(cone));
    const double falloff = p.Number("falloff_degrees", cone);
    if (falloff < 0)
      p.Fail("falloff_degrees", "falloff_degrees must be >= 0, got " + std::to_string(falloff));
    if (falloff > cone) {
      p.Fail("falloff_degrees", "falloff_degrees must be <= cone_degrees (" + std::to_string(cone) +
                                    "), got " + std::to_string(falloff));
    }
    l.cos_total_width = std::cos(cone * kPi / 180.0);
    l.cos_falloff_start = std::cos(falloff * kPi / 180.0);
  } else {
    CheckKeys(p, {"type", "direction", "irradiance"});
    l.type = LightType::kDirectional;
    const Vec3 d = p.Vector("direction");
    if (Length(d) == 0) p.Fail("direction", "direction must be non-zero");
    l.direction = Normalize(d);
    l.irradiance = p.Color("irradiance");
  }
  return l;
}

// XXH64 of the canonical JSON (dump() sorts keys) followed by the bytes of
// every mesh file in shape order: changes to either invalidate caches.
uint64_t HashScene(const json& j, const std::string& file, const std::vector<std::string>& mesh_files) {
  XXH64_state_t* state = XXH64_createState();
  XXH64_reset(state, 0);
  const std::string text = j.dump();
  XXH64_update(state, text.data(), text.size());
  std::vector<char> buffer(1 << 16);
  for (const std::string& path : mesh_files) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      XXH64_freeState(state);
      throw InputError(file, "", "cannot read mesh file " + path);
    }
    while (in) {
      in.read(buffer.data(), std::streamsize(buffer.size()));
      XXH64_update(state, buffer.data(), size_t(in.gcount()));
    }
  }
  const uint64_t h = XXH64_digest(state);
  XXH64_freeState(state);
  return h;
}

}  // namespace

double Scene::BoundingRadius() const { return bounds.Empty() ? 0.0 : 0.5 * Length(bounds.Diagonal()); }

std::unique_ptr<Scene> LoadScene(const std::string& path) {
  const json j = ReadJsonFile(path);
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  return ParseScene(j, path, dir);
}

std::unique_ptr<Scene> ParseScene(const json& j, const std::string& file_for_messages,
                                  const std::string& base_dir) {
  auto scene = std::make_unique<Scene>();
  scene->file = file_for_messages;
  ParamView root(j, file_for_messages, "");
  CheckKeys(root, {"description", "camera", "camera_medium", "media", "materials", "shapes", "lights"});

  scene->description = root.String("description");
  if (scene->description.empty()) root.Fail("description", "say what the scene is for");
  scene->camera = ParseCamera(j.at("camera"), root.Object("camera"));

  std::vector<std::string> names;
  for (ParamView& p : root.ObjectArray("media", false)) {
    scene->media.push_back(ParseMedium(p));
    CheckUniqueName(p, scene->media.back().name, names, "medium");
    names.push_back(scene->media.back().name);
  }
  if (root.Has("camera_medium"))
    scene->camera_medium = scene_loader::LookUpName(root, "camera_medium", names, "medium");

  names.clear();
  for (ParamView& p : root.ObjectArray("materials")) {
    scene->materials.push_back(ParseMaterial(p));
    CheckUniqueName(p, scene->materials.back().name, names, "material");
    names.push_back(scene->materials.back().name);
  }

  std::vector<ParamView> shapes = root.ObjectArray("shapes");
  if (shapes.empty()) root.Fail("shapes", "a scene needs at least one shape");
  std::vector<std::string> mesh_files;
  for (size_t i = 0; i < shapes.size(); ++i) {
    scene->shapes.push_back(
        scene_loader::ParseShape(j.at("shapes")[i], shapes[i], int(i), *scene, base_dir, &mesh_files));
  }

  {
    std::vector<ParamView> lights = root.ObjectArray("lights", false);
    for (size_t i = 0; i < lights.size(); ++i) {
      scene->lights.push_back(ParseLight(lights[i]));
      // Light from infinitely far away through a medium that fills all space
      // is extinguished completely: the scene would render no such light.
      if (scene->lights.back().type == LightType::kDirectional && scene->camera_medium >= 0 &&
          !scene->media[size_t(scene->camera_medium)].sigma_t.IsBlack())
        lights[i].Fail("type",
                       "a directional light cannot shine through \"camera_medium\", which fills all space "
                       "(its light would be attenuated to zero); use a point, spot or area light");
    }
  }
  // Area lights follow the delta lights, one per emissive shape.
  scene->shape_light.assign(scene->shapes.size(), -1);
  for (size_t i = 0; i < scene->shapes.size(); ++i) {
    const Shape& s = scene->shapes[i];
    if (s.emission.IsBlack()) continue;
    Light l;
    l.type = LightType::kArea;
    l.shape = int(i);
    if (s.type == ShapeType::kMesh) l.triangle_cdf = BuildTriangleCdf(s);
    l.area = s.Area();
    scene->shape_light[i] = int(scene->lights.size());
    scene->lights.push_back(std::move(l));
  }
  if (scene->lights.empty()) {
    root.Fail("",
              "the scene has no light: add an entry to \"lights\" or give a shape a non-black \"emission\"");
  }

  for (const Shape& s : scene->shapes) scene->bounds.Extend(s.Bounds());
  scene->hash = HashScene(j, file_for_messages, mesh_files);
  std::vector<bool> pass_through(scene->shapes.size());
  for (size_t i = 0; i < scene->shapes.size(); ++i)
    pass_through[i] = scene->materials[size_t(scene->shapes[i].material)].type == MaterialType::kNull;
  scene->accel = std::make_unique<Accel>(scene->shapes, pass_through);
  return scene;
}

}  // namespace haze
