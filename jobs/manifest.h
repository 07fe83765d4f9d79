// Experiment manifests (docs/experiments.md): parse and check a manifest,
// then expand it into the deterministic list of jobs
// scene x scene-sweep point x method x method-sweep point x seed.
// Every error names the manifest file, the JSON pointer and what was
// expected, and is raised before anything renders.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/graph/pipeline.h"

namespace haze {

struct ManifestScene {
  std::string id;
  std::string file;          // absolute or relative to the manifest's folder, resolved
  nlohmann::json overrides;  // {"/json/pointer": value}, applied before the sweeps
};

struct ManifestMethod {
  std::string id;
  std::string integrator;
  nlohmann::json params;  // {"name": value}
};

/// One sweep axis: a scene value (JSON pointer into the scene) or a method parameter.
struct SweepAxis {
  enum class Target { kScene, kParam };
  Target target = Target::kScene;
  std::string key;   // the pointer ("/media/milky/albedo") or the parameter name
  std::string name;  // short name used in job ids and reports
  std::vector<nlohmann::json> values;
};

struct SweepBlock {
  bool zip = false;  // false: cartesian product of the axes; true: i-th values together
  std::vector<SweepAxis> axes;
};

struct CheckpointSchedule {
  std::vector<double> seconds;  // render seconds
  std::vector<int64_t> passes;
  bool snapshots = false;  // also keep each checkpoint's image (jobs/<id>/checkpoint.<passes>.exr)
};

struct MetricSettings {
  std::vector<std::string> layers;  // empty: "color" and every order layer
  std::string mask = "all";         // "all" or "medium" (pixels whose camera ray meets a medium)
  double epsilon = 1e-2;
  double firefly_k = 10;
  std::vector<double> thresholds{1e-1, 3e-2, 1e-2};  // relMSE levels for time-to-error
};

struct ReferenceSpec {
  std::string integrator = "volpath";
  nlohmann::json params = nlohmann::json::object();
  RenderBudget budget;
  uint64_t seed = 1000003;  // apart from the job seeds, so errors are independent
};

struct Manifest {
  std::string file;  // as given
  nlohmann::json json;
  std::string name, description;
  std::vector<ManifestScene> scenes;
  std::vector<ManifestMethod> methods;
  RenderBudget budget;
  bool charge_tables = false;  // time budgets: a job's tables stage counts against its seconds
  CheckpointSchedule checkpoints;
  std::vector<uint64_t> seeds;
  std::vector<SweepBlock> sweeps;
  ReferenceSpec reference;
  MetricSettings metrics;
  int order_layers = 3;
};

/// One value assigned by a sweep: axis name -> value.
using SweepPoint = std::map<std::string, nlohmann::json>;

struct ExperimentJob {
  std::string id;  // stable: scene.method[.axis=value...].s<seed>
  const ManifestScene* scene = nullptr;
  const ManifestMethod* method = nullptr;
  uint64_t seed = 1;
  SweepPoint scene_sweep, method_sweep;
  nlohmann::json scene_json;                  // scene file + overrides + scene sweep, ready to parse
  std::string scene_base_dir;                 // for relative mesh paths
  std::map<std::string, std::string> params;  // method params + method sweep, as text for ResolveParams
  nlohmann::json params_json;                 // the same, as given (for records)
};

/// Reads and checks a manifest. Throws InputError (file, pointer, expectation).
Manifest LoadManifest(const std::string& path);

/// The jobs in their fixed order. Scene overrides and sweep values are applied
/// and every scene is parsed and every parameter resolved, so a bad value
/// fails here; `only` (a glob on job ids, "" = all) filters the list.
std::vector<ExperimentJob> ExpandManifest(const Manifest& manifest, const std::string& only = "");

/// Applies `value` at `pointer` in a scene document. Array elements may be
/// named ("/media/milky/albedo" finds the medium named milky). Setting
/// "albedo" or "sigma_t" on a medium given by sigma_a/sigma_s converts it to
/// the sigma_t/albedo form first, so sweeps can vary one keeping the other.
/// Throws InputError naming `file` and `where` (the manifest pointer).
void ApplySceneOverride(nlohmann::json& scene, const std::string& pointer, const nlohmann::json& value,
                        const std::string& file, const std::string& where);

/// Text form of a JSON value as a parameter value or in a job id.
std::string ValueText(const nlohmann::json& value);

}  // namespace haze
