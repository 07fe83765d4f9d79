// libFuzzer target: the scene loader (JSON text -> checked Scene). Any input
// must give a Scene or an exception, never a crash, a sanitizer report or a
// hang. Mesh references are confined to the input's folder, where one valid
// closed mesh ("tet.obj") and one open one ("open.obj") exist, so the fuzzer
// reaches the mesh code without reading the rest of the machine.
#include <nlohmann/json.hpp>

#include "engine/scene/scene.h"
#include "tests/fuzz/fuzz_input.h"

namespace {

bool MeshFilesConfined(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("shapes") || !j["shapes"].is_array()) return true;
  for (const auto& s : j["shapes"]) {
    if (!s.is_object() || !s.contains("file")) continue;
    const auto& f = s["file"];
    if (!f.is_string()) continue;
    const std::string name = f.get<std::string>();
    if (name.find('/') != std::string::npos || name.find("..") != std::string::npos) return false;
  }
  return true;
}

void WriteMeshes(const std::string& scene_path) {
  static bool done = false;
  if (done) return;
  done = true;
  const auto dir = std::filesystem::path(scene_path).parent_path();
  std::ofstream(dir / "tet.obj")
      << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  std::ofstream(dir / "open.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = haze::fuzz::WriteInput(data, size, ".json");
  WriteMeshes(path);
  const auto j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (!MeshFilesConfined(j)) return 0;
  try {
    haze::LoadScene(path);
  } catch (const std::exception&) {
  }
  return 0;
}
