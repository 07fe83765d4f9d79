// libFuzzer target: manifests (JSON text -> checked Manifest -> jobs). Scene
// files are confined to the shipped scenes, so expansion (overrides, sweeps,
// scene parsing) runs on real scenes and nothing else is read.
#include <nlohmann/json.hpp>

#include "jobs/manifest.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = haze::fuzz::WriteInput(data, size, ".json");
  try {
    const haze::Manifest m = haze::LoadManifest(path);
    const std::string allowed = std::string(HAZE_SOURCE_DIR) + "/configs/scenes/";
    size_t jobs = 1;
    for (const auto& s : m.scenes)
      if (s.file.rfind(allowed, 0) != 0 || s.file.find("..") != std::string::npos) return 0;
    for (const auto& b : m.sweeps)
      for (const auto& a : b.axes) jobs *= a.values.size();
    if (jobs * m.seeds.size() * m.methods.size() * m.scenes.size() > 256) return 0;  // keep each input fast
    haze::ExpandManifest(m);
  } catch (const std::exception&) {
  }
  return 0;
}
