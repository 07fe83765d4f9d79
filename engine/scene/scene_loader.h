// Internal to the scene loader (scene.cpp, scene_loader_shapes.cpp): helpers
// shared by the parts of ParseScene. Not for use outside engine/scene.
#pragma once

#include <initializer_list>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/scene/scene.h"
#include "engine/util/json_params.h"

namespace haze::scene_loader {

/// Marks `keys` as the allowed ones and reports any other key of the
/// object. Called before reading values so that a misspelt key is reported
/// as unknown rather than as a missing required key.
void CheckKeys(ParamView& p, std::initializer_list<const char*> keys);

/// Index of the name stored at p[key] among `names`; throws at that key,
/// listing the known names, when it is not there. `kind` is e.g. "material".
int LookUpName(ParamView& p, const std::string& key, const std::vector<std::string>& names,
               const std::string& kind);

/// Parses /shapes/<index> into a world-space shape. Materials and media must
/// already be parsed. Appends the resolved path of a mesh file to mesh_files.
Shape ParseShape(const nlohmann::json& raw, ParamView p, int index, const Scene& scene,
                 const std::string& base_dir, std::vector<std::string>* mesh_files);

}  // namespace haze::scene_loader
